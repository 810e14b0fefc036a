"""Diffusion Policy (Chi et al.): vision-only; the visual token and proprioception condition the diffusion head."""
