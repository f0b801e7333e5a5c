import os
import sys

from hypothesis import settings

sys.path.insert(0, os.path.dirname(__file__))
import synthetic  # noqa: E402,F401  (registers the synthetic robot)

settings.register_profile("ci", derandomize=True, deadline=None, max_examples=50, print_blob=True)
settings.register_profile("dev", deadline=None, max_examples=50)
settings.load_profile("ci" if os.environ.get("CI") else "dev")
