"""Visual token v_t: one ResNet-18 per camera view (no weight sharing), GroupNorm, 512-d per view.

torchvision cannot be used beside this torch build, so the ResNet-18 is written out here. As in
Diffusion Policy, BatchNorm is replaced by GroupNorm (batch statistics are unreliable with small,
highly correlated robot batches) and the network is trained from scratch.
In `obs_mode="state"` an MLP over the perceived object state produces a token of the same size d.
"""

import torch
from torch import nn

EMBED_PER_VIEW = 512  # each view's global embedding; three views give d = 1536
CROP_RATIO = 0.9  # random crop at train time, centre crop at eval (76 of 84 pixels)


def _group_norm(channels):
    return nn.GroupNorm(num_groups=max(1, channels // 16), num_channels=channels)


class BasicBlock(nn.Module):
    def __init__(self, c_in, c_out, stride):
        super().__init__()
        self.conv1 = nn.Conv2d(c_in, c_out, 3, stride, 1, bias=False)
        self.norm1 = _group_norm(c_out)
        self.conv2 = nn.Conv2d(c_out, c_out, 3, 1, 1, bias=False)
        self.norm2 = _group_norm(c_out)
        self.down = None
        if stride != 1 or c_in != c_out:
            self.down = nn.Sequential(nn.Conv2d(c_in, c_out, 1, stride, bias=False), _group_norm(c_out))

    def forward(self, x):
        identity = x if self.down is None else self.down(x)
        out = torch.relu(self.norm1(self.conv1(x)))
        out = self.norm2(self.conv2(out))
        return torch.relu(out + identity)


class ResNet18(nn.Module):
    """ResNet-18 trunk with GroupNorm and global average pooling: (B, 3, H, W) -> (B, 512)."""

    def __init__(self, width=64):
        super().__init__()
        self.stem = nn.Sequential(
            nn.Conv2d(3, width, 7, 2, 3, bias=False), _group_norm(width), nn.ReLU(), nn.MaxPool2d(3, 2, 1)
        )
        chans = [width, width * 2, width * 4, width * 8]
        layers, c_in = [], width
        for i, c in enumerate(chans):
            layers += [BasicBlock(c_in, c, 1 if i == 0 else 2), BasicBlock(c, c, 1)]
            c_in = c
        self.layers = nn.Sequential(*layers)
        self.out_dim = chans[-1]

    def forward(self, x):
        return self.layers(self.stem(x)).mean(dim=(2, 3))


def crop(images, ratio, train):
    """Random (train) or centre (eval) crop of (B, 3, H, W) images to ratio * size."""
    _, _, h, w = images.shape
    ch, cw = int(round(h * ratio)), int(round(w * ratio))
    if train:
        top = torch.randint(0, h - ch + 1, (1,)).item()
        left = torch.randint(0, w - cw + 1, (1,)).item()
    else:
        top, left = (h - ch) // 2, (w - cw) // 2
    return images[:, :, top:top + ch, left:left + cw]


class MultiViewEncoder(nn.Module):
    """One ResNet-18 per view -> concatenated visual token v_t: dict of (B, H, W, 3) uint8 -> (B, 512 * views)."""

    def __init__(self, views, crop_ratio=CROP_RATIO, width=64):
        super().__init__()
        self.views = tuple(views)
        self.crop_ratio = crop_ratio
        self.encoders = nn.ModuleDict({v: ResNet18(width) for v in self.views})
        self.out_dim = sum(e.out_dim for e in self.encoders.values())

    def forward(self, images):
        feats = []
        for v in self.views:
            x = images[v].permute(0, 3, 1, 2).float() / 255.0  # (B, 3, H, W) in [0, 1]
            # contiguous: the permuted, cropped view is channels-last strided, on which the CPU
            # convolutions and GroupNorm run about twice as slow (docs/performance.md).
            x = crop(x, self.crop_ratio, self.training).contiguous()
            feats.append(self.encoders[v](x))
        return torch.cat(feats, dim=-1)


class StateEncoder(nn.Module):
    """State-mode visual token: an MLP over the perceived object state (B, D) -> (B, d)."""

    def __init__(self, state_dim, out_dim, hidden=256):
        super().__init__()
        self.net = nn.Sequential(nn.Linear(state_dim, hidden), nn.Mish(), nn.Linear(hidden, hidden), nn.Mish(),
                                 nn.Linear(hidden, out_dim))
        self.out_dim = out_dim

    def forward(self, state):
        return self.net(state)


def make_visual_encoder(obs_mode, cameras, state_dim, d_model):
    """The planner's visual token v_t (d) for one obs mode: (views, encoder, projection).

    image: one ResNet-18 per view (512 each), projected to d only when a profile asks for another size;
    state: an MLP over the perceived object state (views = ())."""
    if obs_mode == "image":
        encoder = MultiViewEncoder(tuple(cameras))
        proj = nn.Identity() if encoder.out_dim == d_model else nn.Linear(encoder.out_dim, d_model)
        return tuple(cameras), encoder, proj
    return (), StateEncoder(state_dim, d_model), nn.Identity()
