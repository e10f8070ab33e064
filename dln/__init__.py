"""deep_local_nav's Python package: learning (features, networks, training, export), worlds
(maps and scenario suites), evaluation (the referee and Table II), ROS orchestration, and the
parameter and robot-description readers. `source scripts/env` puts it on PYTHONPATH."""
import os

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONFIG_DIR = os.environ.get("DLN_CONFIG_DIR") or os.path.join(REPO, "config")
