"""`era bench TARGET`: benchmarks that print figures. Targets come from the entry-point group
``era.bench`` (each a ``register(subparsers)``), so sim_node and others add their own."""
from __future__ import annotations

from era_ros.cli.main import load_verbs


def register(subparsers) -> None:
    p = subparsers.add_parser("bench", help="benchmarks that print figures (transport, sim, context, ...)")
    load_verbs("era.bench", p.add_subparsers(dest="target", metavar="TARGET", required=True))
