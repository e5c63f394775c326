"""Evaluation: the benchmark (`lerobot-door-benchmark`), its jobs and launchers, the report, inference speed,
contact error and the sweeps (`lerobot-door-sweep`)."""
