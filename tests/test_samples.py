"""data/make_samples.py reproduces the committed sample files byte for byte."""

import runpy

from tests.support.paths import DATA


def test_the_generator_reproduces_the_committed_samples():
    render = runpy.run_path(str(DATA / "make_samples.py"))["render"]
    for name, data in render().items():
        assert (DATA / name).read_bytes() == data, f"data/{name} is stale: run python data/make_samples.py"
