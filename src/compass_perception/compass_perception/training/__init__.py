"""Training, evaluation and inference commands for CompassNet."""
