"""The trainer of the agent's policy, in wings: epl/ (Embodied Prior Learning, ERA's first stage), rl/
(online turn-level PPO, its second), evaluation/ (the harness that scores a model through the graph),
pipeline/ (the stages end to end, as `era demo` and `era experiment` run them), run/ (what every training
run shares: settings, folder, processes) and commands/ (one thin module per `era` verb)."""
