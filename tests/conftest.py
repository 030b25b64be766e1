"""Test-wide settings: offline models, a private DDS domain so parallel runs and other graphs on the
machine never see each other's topics, and OpenMP threads that sleep rather than spin while they wait:
the suite's node processes and torch threads share two cores, and a spinning thread holds the core the
thread it waits for needs (docs/decisions.md)."""
import os
import random

from era_ros.offline import stay_offline

stay_offline()
os.environ.setdefault("ROS_DOMAIN_ID", str(random.Random(os.getpid()).randint(110, 230)))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
