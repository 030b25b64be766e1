"""Embodied Prior Learning, ERA's first stage: the supervised samples (sample), the prior datasets built
from bags (datasets, priors/), the demonstrations recorded through the graph (demonstrations), the
curricula (curriculum) and the SFT loop that runs them (sft, shared_prefix), and the tiny model's reading
pretraining (reading)."""
