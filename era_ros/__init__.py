"""What every part of the ERA graph shares: the contract, units, formats and tooling.

Importing era_ros selects the project's FastDDS profile (era_ros/contract/fastdds.xml: shared memory large
enough for a whole 500x500 observation) for this process and the nodes it starts, unless the user set
their own FASTRTPS_DEFAULT_PROFILES_FILE or ERA_FASTDDS_PROFILE=0. It must happen before rclpy.init.
"""
import os
from pathlib import Path

if os.environ.get("ERA_FASTDDS_PROFILE", "1") != "0":
    os.environ.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", str(Path(__file__).parent / "contract" / "fastdds.xml"))
