"""What every training run shares: its settings as flags and YAML (config), its folder on disk with
metrics, plots and checkpoints (folder), and its processes under torchrun (processes)."""
