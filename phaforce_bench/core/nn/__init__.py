"""Network components shared by every method: visual encoder, force encoder, diffusion U-Net, normalizer."""
