"""The four Embodied Prior Learning data sources of the paper, each built from recorded bags (or, for the
external-knowledge prior, from local files): raw trajectories, trajectory-augmented priors,
environment-anchored priors and external-knowledge priors. Every builder returns trainer.epl.sample.Sample
lists, so the EPL trainer never needs to know which source a sample came from."""
