"""The `era` command: its entry point, the one report helper every verb prints through, benchmarks."""
