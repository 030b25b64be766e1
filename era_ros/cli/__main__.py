import sys

from era_ros.cli.main import main

sys.exit(main())
