"""CompassNet: point encoder, text encoder, ICI and BCR (paper names kept)."""
