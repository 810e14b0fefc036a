"""DP (force-concat): Diffusion Policy whose condition also concatenates the pooled force embedding."""
