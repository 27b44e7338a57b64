"""docs/errata.md: every "ERRATA n" cited anywhere has an entry, every entry names
tests that exist, and the two entries without a closed-form test are checked here."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from heapflow import Material, exact

ROOT = Path(__file__).resolve().parents[1]
ERRATA = ROOT / "docs" / "errata.md"
# "ERRATA 6", "ERRATA 1, 2, 11, 12"
CITATION = re.compile(r"ERRATA((?:[ ,]+(?:and )?\d+)+)")


def _entries() -> dict[int, str]:
    text = ERRATA.read_text("utf-8")
    parts = re.split(r"^## (\d+)\. ", text, flags=re.M)
    return {int(n): body for n, body in zip(parts[1::2], parts[2::2], strict=True)}


def _sources():
    for sub in ("src", "docs", "tests", "examples"):
        for path in (ROOT / sub).rglob("*"):
            if path.suffix in {".py", ".md", ".toml", ".html"} and path.is_file():
                if path != Path(__file__).resolve():
                    yield path
    yield ROOT / "README.md"


def test_entries_are_numbered_one_to_fifteen():
    assert sorted(_entries()) == list(range(1, 16))


def test_every_citation_resolves_to_an_entry():
    entries = _entries()
    cited: dict[int, list[str]] = {}
    for path in _sources():
        text = path.read_text("utf-8", errors="replace")
        for match in CITATION.finditer(text):
            for n in re.findall(r"\d+", match.group(1)):
                cited.setdefault(int(n), []).append(str(path.relative_to(ROOT)))
        assert "ERRATA.md" not in text, f"{path}: cite docs/errata.md, not ERRATA.md"
    assert cited, "no ERRATA citation found: the pattern is broken"
    missing = {n: where for n, where in cited.items() if n not in entries}
    assert not missing, f"cited but not in docs/errata.md: {missing}"


@pytest.mark.parametrize("n", range(1, 16))
def test_each_entry_says_printed_corrected_verified_and_test(n):
    body = _entries()[n]
    for field in ("**Printed:**", "**Corrected:**", "**Verified:**", "**Test:**"):
        assert field in body, f"errata {n} lacks {field}"
    for file, name in re.findall(r"`(tests/[\w/]+\.py)::(\w+)`", body):
        source = (ROOT / file).read_text("utf-8")
        assert re.search(rf"^\s*def {name}\(", source, re.M), f"{file}::{name}"


def test_errata_8_interval_of_e5004_is_that_of_e5009():
    rng = np.random.default_rng(8)
    v, vu = rng.uniform(0.1, 5, (2, 200))
    vd = v * vu / (v + 2 * vu)  # Eq. (e5005)
    s = v + vu
    e5004_end = (v - vd) * s * (v + 2 * vu) / (v * vu**2)  # in units of r0/theta_f
    np.testing.assert_allclose(e5004_end, s**2 / vu**2, rtol=1e-13)  # Eq. (e5009)
    assert np.all(e5004_end > s / vu)  # longer than Eq. (e5003)'s interval
    # ... while the functions agree: the slopes of Eqs. (e5003) and (e5004) are equal.
    np.testing.assert_allclose(
        v * vu / ((v - vd) * s), vu * (v + 2 * vu) / s**2, rtol=1e-13
    )


@pytest.mark.parametrize("v_u", [0.4, 1.0, 1 / 0.3])
def test_errata_9_only_r_breaks_run_downhill(v_u):
    sol = exact.empty_constant(Material(v=1.0, v_u=v_u, theta_f=0.5), 0.1)
    t2, t3 = (float(sol.event_time(n)) for n in (2, 3))
    eps = 1e-6
    for t in np.linspace(t2, t3, 7)[1:-1]:
        xb = -sol.material.v * (t - t2)  # the break running downhill from the wall
        if xb <= float(sol.front(t)) + 10 * eps:
            continue
        x = np.array([xb - 2 * eps, xb - eps, xb + eps, xb + 2 * eps])
        r, h = sol.r(x, t), sol.h(x, t)
        dr = np.diff(r)[[0, 2]] / eps
        dh = np.diff(h)[[0, 2]] / eps
        assert abs(dr[0] - dr[1]) > 1e-3  # r bends there
        assert dh[0] == pytest.approx(dh[1], abs=1e-6)  # h does not
