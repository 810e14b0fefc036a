"""Configuration of PhaForce: the shared paper defaults plus CAP's, Slow's and Fast's (paper Sec. IV-C).

The three ablations of the paper's Table "ablation" are switches of this one config (each a registered method
whose config class only changes a default): phase_belief="uniform" (w/o PB), fusion="attention" (w/o ORI),
use_fast=False (w/o Fast).
"""

from dataclasses import dataclass, field
from typing import ClassVar

from phaforce_bench.core.data import ACTION_HISTORY, CONTACT_FUTURE_WINDOW, PHASE_OFFSET
from phaforce_bench.core.policy.base import ADDED_LATER, PolicyConfig
from phaforce_bench.lib.checks import check_height_jitter

PHASE_BELIEFS = ("learned", "uniform")
FUSIONS = ("ori", "attention")


@dataclass
class PhaForceConfig(PolicyConfig):
    method: str = "phaforce"
    # CAP (Sec. III-B)
    contact_future_window: int = CONTACT_FUTURE_WINDOW  # K_f = 8
    phase_offset: int = PHASE_OFFSET  # delta = 3
    phase_loss_weight: float = 2.0  # lambda_phi
    cap_hidden: int = 256  # the fusing MLP ("small"; width not given)
    cap_vision_width: int = 64  # ResNet-18 base width of CAP's per-view encoders (the cpu profile: 16, see below)
    cap_train_steps: int = 20_000  # CAP's stage (the paper gives no schedule; CAP is small, 1/5 of Slow's)
    # Beyond the paper (state mode): in CAP's stage only, each frame's absolute heights (the TCP's z, the task's
    # object heights) shift by one offset from U(-h, h), m. The demonstrations hold the scene's heights fixed, so a
    # CAP trained on them can read contact from the height alone and miss it on a raised board (diag cap-cues);
    # the jitter leaves it the wrench. Slow, Fast and every other method train on the heights as recorded.
    cap_height_jitter: float = field(default=0.0, metadata=ADDED_LATER)
    # Slow (Sec. III-C)
    num_heads: int = 8  # H, d_k = d / H
    force_hidden: int = 128  # TCN channels of every force encoder ("lightweight"; not given)
    d_force: int = 256  # d_f of the pooled force embedding f_t^emb (CAP, Fast)
    fusion: str = "ori"  # "ori": v' = v + alpha g^c Delta_perp; "attention": Delta_t (w/o ORI)
    phase_belief: str = "learned"  # "learned": CAP's p_t; "uniform": 1/K in training and at test (w/o PB)
    # Fast (Sec. III-D)
    use_fast: bool = True  # False: no Fast corrector (w/o Fast)
    fast_hidden: int = 128
    # Fast's own TCN: narrow, so its f_c call fits well inside a control period on one CPU core (docs/performance.md)
    fast_force_hidden: int = 32
    action_history: int = ACTION_HISTORY  # steps of h_t^slow
    fast_train_steps: int = 20_000
    profiles: ClassVar[dict] = {
        # cap_vision_width 16: narrow ResNet-18s, so CAP's three views fit the 41.7 ms control period in image mode
        # on one CPU core (docs/performance.md).
        "cpu": {"force_hidden": 32, "d_force": 64, "cap_hidden": 128, "fast_hidden": 64, "cap_vision_width": 16,
                "cap_train_steps": 1500, "fast_train_steps": 1500},
        "quick": {"force_hidden": 32, "d_force": 64, "cap_hidden": 128, "fast_hidden": 64, "cap_vision_width": 16,
                  "cap_train_steps": 500, "fast_train_steps": 500},
        "smoke": {"force_hidden": 16, "d_force": 32, "cap_hidden": 32, "fast_hidden": 32, "fast_force_hidden": 16,
                  "num_heads": 4, "cap_train_steps": 10, "fast_train_steps": 10},
    }

    # cpu, wiping: CAP trained on height-jittered frames. The demonstrations' board stands at one height, so a CAP
    # trained on them can read contact from the TCP's height and miss it on the raised board, which shuts Fast's
    # route and Slow's force gate; 4 cm of jitter leaves it the wrench (see docs/methods/phaforce.md).
    task_profiles: ClassVar[dict] = {"cpu": {"wipe-id": {"cap_height_jitter": 0.04}}}

    def __post_init__(self):
        super().__post_init__()
        check_height_jitter(self.cap_height_jitter, self.obs_mode, name="cap_height_jitter")
        for name, allowed in (("fusion", FUSIONS), ("phase_belief", PHASE_BELIEFS)):
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name}={getattr(self, name)!r}: expected one of {allowed}")
        if self.d_model % self.num_heads:
            raise ValueError(f"d_model={self.d_model} is not divisible by num_heads={self.num_heads} (d_k = d / H)")


@dataclass
class PhaForceWoPBConfig(PhaForceConfig):
    method: str = "phaforce_wo_pb"
    phase_belief: str = "uniform"


@dataclass
class PhaForceWoORIConfig(PhaForceConfig):
    method: str = "phaforce_wo_ori"
    fusion: str = "attention"


@dataclass
class PhaForceWoFastConfig(PhaForceConfig):
    method: str = "phaforce_wo_fast"
    use_fast: bool = False
