"""Scoring a model through the graph: the evaluation harness (harness) and episode GIFs (episode_gif)."""
