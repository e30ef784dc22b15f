"""Every Python snippet of the package's README and of the repository's README runs as written,
each on its own (its imports included), in a folder that holds the policy file the snippets
load (`runs/moseac/policy.safetensors`, a tiny run exported by `vts`). Only the training budget
differs: every `.learn(N)` learns 120 steps, so that a snippet takes seconds."""

import contextlib
import io
import re
import shutil
from pathlib import Path

import pytest
import torch

from test_policy import run  # noqa: F401 (the fixture: a trained and exported run)

ROOT = Path(__file__).resolve().parents[3]
READMES = [ROOT / "crates" / "vts-env-py" / "README.md", ROOT / "README.md"]
SNIPPET = re.compile(r"^```python\n(.*?)^```", re.MULTILINE | re.DOTALL)
LEARN = re.compile(r"\.learn\(\s*[\d_]+")


def snippets():
    found = []
    for readme in READMES:
        for n, match in enumerate(SNIPPET.finditer(readme.read_text()), start=1):
            found.append(pytest.param(match.group(1), id=f"{readme.relative_to(ROOT)}#{n}"))
    return found


def test_the_readmes_have_their_snippets():
    # The package's README: the environment, the two wrappers and the policy at least; the
    # repository's: the wrappers. A change of the fence that hid them from the test fails here.
    ids = [p.id for p in snippets()]
    assert "README.md#1" in ids and sum(i.startswith("crates/") for i in ids) >= 4


@pytest.mark.parametrize("code", snippets())
def test_a_readme_snippet_runs_as_written(code, run, tmp_path, monkeypatch):
    _, policy = run
    (tmp_path / "runs" / "moseac").mkdir(parents=True)
    shutil.copy(policy, tmp_path / "runs" / "moseac" / "policy.safetensors")
    monkeypatch.chdir(tmp_path)
    torch.set_num_threads(1)
    short = LEARN.sub(".learn(120", code)
    with contextlib.redirect_stdout(io.StringIO()):
        exec(compile(short, "<README snippet>", "exec"), {"__name__": "__readme__"})
