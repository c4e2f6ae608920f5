"""notebooks/paper.ipynb executed headless: `jupyter nbconvert --to
notebook --execute` with a kernel that is /usr/bin/python3 (Debian's, which
sees the build's package through PYTHONPATH), matplotlib's Agg backend, and
the figures written to the build folder. Fails if any cell fails (the
notebook asserts its own checks: LSE against LS, the table against the
arrays, the drawn arm against the ee_* columns)."""
import json
import os
import subprocess
import time

import nbformat

SRC = os.environ.get("CAPTURE_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
NOTEBOOK = os.path.join(SRC, "notebooks", "paper.ipynb")
FIGURES = ("strobes", "lse_vs_ls", "abscissa_joints", "capture_error", "campaign")


def test_notebook_executes(tmp_path):
    out = os.environ.get("CAPTURE_NOTEBOOK_OUT") or str(tmp_path / "out")
    figures = os.path.join(out, "figures")
    os.makedirs(figures, exist_ok=True)
    for name in FIGURES:
        if os.path.exists(os.path.join(figures, name + ".png")):
            os.remove(os.path.join(figures, name + ".png"))
    # A kernel of our own, so that no user-installed "python3" kernel (another
    # interpreter) is picked: /usr/bin/python3 -m ipykernel_launcher.
    kernels = tmp_path / "jupyter" / "kernels" / "capture-python3"
    kernels.mkdir(parents=True)
    (kernels / "kernel.json").write_text(json.dumps({
        "argv": ["/usr/bin/python3", "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "Python 3 (/usr/bin/python3)", "language": "python"}))
    env = dict(os.environ, JUPYTER_PATH=str(tmp_path / "jupyter"), MPLBACKEND="Agg",
               CAPTURE_FIGURES_DIR=figures, PYDEVD_DISABLE_FILE_VALIDATION="1",
               MPLCONFIGDIR=str(tmp_path / "mpl"), JUPYTER_RUNTIME_DIR=str(tmp_path / "runtime"),
               IPYTHONDIR=str(tmp_path / "ipython"))
    t0 = time.monotonic()
    r = subprocess.run(["/usr/bin/jupyter", "nbconvert", "--to", "notebook", "--execute", NOTEBOOK,
                        "--output-dir", out, "--ExecutePreprocessor.kernel_name=capture-python3",
                        "--ExecutePreprocessor.timeout=120"],
                       env=env, cwd=os.path.dirname(NOTEBOOK), capture_output=True, text=True)
    elapsed = time.monotonic() - t0
    assert r.returncode == 0, r.stderr[-4000:]
    print(f"notebook executed in {elapsed:.1f} s")

    nb = nbformat.read(os.path.join(out, "paper.ipynb"), as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code and all(c.get("execution_count") for c in code), "a cell did not run"
    errors = [o for c in code for o in c.outputs if o.output_type == "error"]
    assert not errors, errors
    text = "".join(o.get("text", "") for c in code for o in c.outputs if o.output_type == "stream")
    # The table's rows: every case, both solvers, and the campaign's line.
    for label in ("45°, parametric", "45°, free-shape", "0°, parametric", "0°, free-shape"):
        assert text.count(label) == 3, label  # two rows of the table and one of the ratios
    assert "80 runs" in text and "worst LSE peak" in text
    # The committed figures are what the notebook makes: PNGs without metadata, the same bytes every run.
    for name in FIGURES:
        with open(os.path.join(figures, name + ".png"), "rb") as f:
            png = f.read()
        assert png[:8] == b"\x89PNG\r\n\x1a\n", name
        with open(os.path.join(SRC, "docs", "figures", "python", name + ".png"), "rb") as f:
            assert png == f.read(), f"{name}.png differs from docs/figures/python/{name}.png: re-run the notebook"


def readme_python_blocks():
    """The ```python blocks of README.md's section "Python"."""
    with open(os.path.join(SRC, "README.md"), encoding="utf-8") as f:
        text = f.read()
    section = text.split("\n## Python", 1)[1].split("\n## ", 1)[0]
    return [b.split("```", 1)[0] for b in section.split("```python\n")[1:]]


def test_readme_five_lines(tmp_path):
    """The README's five lines run as written (from a folder with the source
    tree's scenarios/) and plot the LS twin's reaction torque."""
    block = readme_python_blocks()[0]
    assert len(block.strip().splitlines()) == 5, block
    os.symlink(os.path.join(os.path.abspath(SRC), "scenarios"), tmp_path / "scenarios")
    r = subprocess.run(["/usr/bin/python3", "-c", block], cwd=tmp_path, capture_output=True, text=True,
                       env=dict(os.environ, MPLBACKEND="Agg", MPLCONFIGDIR=str(tmp_path / "mpl")))
    assert r.returncode == 0, r.stderr
    with open(tmp_path / "reaction_torque.png", "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"
