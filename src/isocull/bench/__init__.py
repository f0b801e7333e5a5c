"""The benchmarks behind ``isocull bench`` (:mod:`isocull.bench.suite`) and the Ray backend's (:mod:`isocull.bench.ray`).

Every figure is a ratio against a baseline measured in the same run (numpy, exhaustive search, the
local engine), as docs/benchmarks.md records them with their commands.
"""
