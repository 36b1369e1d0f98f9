"""The committed default checkpoints (see README.md here for the commands that reproduce them)."""
