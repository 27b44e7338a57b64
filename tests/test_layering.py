"""`import heapflow` stays light: the core never pulls in the heavy upper layers."""

import subprocess
import sys


def test_import_heapflow_loads_no_heavy_library():
    code = (
        "import sys, heapflow, heapflow.exact;"
        "heavy = [m for m in ('xarray', 'matplotlib', 'dask', 'numba', 'panel')"
        " if m in sys.modules];"
        "print(','.join(heavy))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "", f"imported at `import heapflow`: {out.stdout}"
