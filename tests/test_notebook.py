"""The example notebook ``examples/custom_acc_to_ring.ipynb`` runs top to bottom (nbclient, a fresh kernel)."""

from __future__ import annotations

import pathlib

import pytest

NOTEBOOK = pathlib.Path(__file__).resolve().parents[1] / "examples" / "custom_acc_to_ring.ipynb"


@pytest.fixture(scope="module")
def nb():
    # Imported here, not at collection: only the worker that runs these tests pays for nbformat/nbclient.
    nbformat = pytest.importorskip("nbformat", reason="nbformat is not installed (pip install '.[test]')")
    nbclient = pytest.importorskip("nbclient", reason="nbclient is not installed (pip install '.[test]')")
    pytest.importorskip("ipykernel", reason="ipykernel is not installed (pip install '.[test]'): no kernel to run")
    return nbformat, nbclient


def test_notebook_runs(nb, tmp_path):
    nbformat, nbclient = nb
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    client = nbclient.NotebookClient(notebook, timeout=300, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    outputs = [o for c in notebook.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    text = "\n".join(str(o.get("text", "")) for o in outputs)
    assert "['v_leader'] ['v']" in text
    html = [o["data"]["text/html"] for o in outputs if "text/html" in o.get("data", {})]
    assert any("<table" in h for h in html)  # the results' _repr_html_
    assert any("image/png" in o.get("data", {}) for o in outputs)  # the Bode and region figures


def test_notebook_is_stored_without_outputs(nb):
    nbformat, _ = nb
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    assert all(not c.get("outputs") for c in notebook.cells if c.cell_type == "code")
