"""Performance measurements of the workbench, each against a baseline run in the same process.

Run on demand, never in CI: ``python -m benchmarks [--json] [--only SECTION ...]``.
"""
