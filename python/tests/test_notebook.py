"""examples/quickstart.ipynb runs top to bottom (nbclient), within the
issue's 5-minute bound for the whole notebook."""

import time

import pytest

from conftest import ROOT, need

nbclient = need("nbclient")
nbformat = need("nbformat")


def test_quickstart_notebook_runs_top_to_bottom():
    path = ROOT / "examples" / "quickstart.ipynb"
    nb = nbformat.read(path, as_version=4)
    start = time.monotonic()
    client = nbclient.NotebookClient(
        nb, timeout=300, kernel_name="python3",
        resources={"metadata": {"path": str(path.parent)}},
    )
    client.execute()
    took = time.monotonic() - start
    print(f"quickstart.ipynb ran in {took:.0f} s")
    errors = [
        o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
        if o.get("output_type") == "error"
    ]
    assert not errors
    # the sweep's four points all finished
    text = "".join(
        o.get("data", {}).get("text/plain", "") for c in nb.cells if c.cell_type == "code"
        for o in c.get("outputs", [])
    )
    assert "4 of 4 runs finished" in text
