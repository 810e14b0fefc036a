"""Frozen TorchScript copies of modules for batch-1 inference on a CPU.

At batch 1 the networks here are a few hundred small ops whose dispatch overhead rivals their
arithmetic; a frozen TorchScript graph removes most of the Python and dispatch cost and returns the
eager numbers. One `FrozenCopy` per call site holds the copy and rebuilds it whenever an input's
shape, dtype or device, a key of the caller's, or any weight changes (parameter version counters
move on every in-place update: optimiser steps, load_state_dict, EMA copies). Copies and pickles of
the owner drop it; it is rebuilt on demand.

TorchScript is deprecated from PyTorch 2.9 on, and its warnings are silenced here on purpose: it is
still the fastest batch-1 CPU path measured on this machine (a cpu-profile U-Net step: 1.4 ms frozen,
2.2 ms under torch.compile after 15-37 s of compilation, 2.4 ms eager). The fast path is optional:
the eager network is the reference, tests hold the copies to it, and it remains if TorchScript goes.
"""

import warnings

import torch


def trace(module, inputs):
    """torch.jit.trace of an eval-mode module (shape checks become constants of the traced shapes,
    which is what a FrozenCopy keys on)."""
    return torch.jit.trace(module.eval(), inputs)


class FrozenCopy:
    def __init__(self):
        self._cache = None  # (key, frozen module)

    def get(self, build, params, *inputs, key=()):
        """The frozen `build(inputs)` (a TorchScript module, e.g. trace(...)) for these example inputs
        (tensors or lists of tensors), up to date with `params`, the parameters and buffers it reads."""
        full_key = (key, _describe(inputs), tuple(p._version for p in params))
        if self._cache is None or self._cache[0] != full_key:
            with warnings.catch_warnings():  # TorchScript deprecation; tracer warnings on shape checks
                warnings.simplefilter("ignore")
                self._cache = (full_key, torch.jit.freeze(build(inputs)))
        return self._cache[1]

    def __getstate__(self):
        return {"_cache": None}

    def __setstate__(self, state):
        self._cache = None


def _describe(inputs):
    if torch.is_tensor(inputs):
        return (tuple(inputs.shape), inputs.dtype, inputs.device)
    return tuple(_describe(x) for x in inputs)


class FrozenInference:
    """Mixin of an nn.Module with an inference fast path. After optimize_for_inference(), calls in
    eval mode without gradients may run `self.frozen(build, *inputs)`: a FrozenCopy of build(inputs)
    kept up to date with all of the module's parameters and buffers."""

    traced = False

    def optimize_for_inference(self, enabled=True):
        self.traced = enabled
        self._weights = [*self.parameters(), *self.buffers()]  # what a frozen copy bakes in
        self._frozen = FrozenCopy()
        return self

    def use_frozen(self):
        return self.traced and not self.training and not torch.is_grad_enabled()

    def frozen(self, build, *inputs, key=()):
        return self._frozen.get(build, self._weights, *inputs, key=key)
