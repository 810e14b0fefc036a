"""Frozen TorchScript copies of modules for batch-1 inference on a CPU.

At batch 1 the networks here are a few hundred small ops whose dispatch overhead rivals their
arithmetic; a frozen TorchScript graph removes most of the Python and dispatch cost and returns the
eager numbers. One `FrozenCopy` per call site holds one copy per input signature (shape, dtype,
device and a key of the caller's: a module called at two batch sizes, e.g. PhaForce's CAP on the
planner's two frames and on the corrector's one, keeps two) and rebuilds them when any weight
changes (parameter version counters move on every in-place update: optimiser steps, load_state_dict,
EMA copies). One copy per signature, not one in all: alternating shapes would re-trace at every call,
and each trace keeps memory, so an evaluation would grow without bound. Copies and pickles of the owner drop
them; they are rebuilt on demand.

TorchScript is deprecated from PyTorch 2.9 on, and its warnings are silenced here on purpose: it is
still the fastest batch-1 CPU path, ahead of torch.compile (which also costs a long compilation) and of
eager mode (docs/performance.md). The fast path is optional:
the eager network is the reference, tests hold the copies to it, and it remains if TorchScript goes.
"""

import warnings

import torch


def trace(module, inputs):
    """torch.jit.trace of an eval-mode module (shape checks become constants of the traced shapes,
    which is what a FrozenCopy keys on)."""
    return torch.jit.trace(module.eval(), inputs)


MAX_SIGNATURES = 8  # frozen copies kept per call site (the oldest goes first)


class FrozenCopy:
    def __init__(self):
        self._cache = {}  # (key, input signature) -> frozen module, all for self._versions
        self._versions = None  # the weights' version counters the copies were built from

    def get(self, build, params, *inputs, key=()):
        """The frozen `build(inputs)` (a TorchScript module, e.g. trace(...)) for these example inputs
        (tensors or lists of tensors), up to date with `params`, the parameters and buffers it reads."""
        versions = tuple(p._version for p in params)
        if versions != self._versions:  # weights changed: every copy is stale
            self._cache, self._versions = {}, versions
        signature = (key, _describe(inputs))
        if signature not in self._cache:
            if len(self._cache) >= MAX_SIGNATURES:
                del self._cache[next(iter(self._cache))]
            with warnings.catch_warnings():  # TorchScript deprecation; tracer warnings on shape checks
                warnings.simplefilter("ignore")
                self._cache[signature] = torch.jit.freeze(build(inputs))
        return self._cache[signature]

    def __getstate__(self):
        return {"_cache": {}, "_versions": None}

    def __setstate__(self, state):
        self._cache, self._versions = {}, None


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
