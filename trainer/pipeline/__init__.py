"""The ERA pipeline end to end: its stages (stages), `era demo`'s run of them (demo) and the paper's
ablations over them (ablations)."""
