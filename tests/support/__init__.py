"""What the tests, the fuzzers and the benchmarks share, imported one way:
``from tests.support.<module> import ...`` (no test imports another test module).

- ``paths``: the checkout, its sample data, the real-world corpus.
- ``cli``: running mocapctl, in this process (``main_cli``) or as real processes.
- ``streams``: small skeletons and takes, and streams built from arrays or read back.
- ``samples``: small files in the formats' own text (ASF/AMC, deep BVH chains).
- ``gait``: which way a walking figure faces, steps and goes, from ``mocapctl fk`` positions.
- ``mutations``: small random edits of a valid file, for the readers' property tests.
- ``fuzz_targets``: every reader as a fuzz target with its seeds (hypothesis and atheris).
- ``browser``: a headless Chromium driven over the DevTools protocol (load a page, run
  JavaScript in it, take a screenshot); tests using it skip where no Chromium is installed.

``tests/conftest.py`` holds only the fixtures, built on these.
"""
