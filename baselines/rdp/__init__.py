"""Reactive Diffusion Policy (Xue et al. 2025): latent diffusion at f_s, a force-conditioned causal decoder at f_c."""
