"""engine"""

from isocull.engine.evaluate import evaluate_poses

__all__ = ["evaluate_poses"]
