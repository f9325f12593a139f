"""The seeds of every draw, derived in one place (pvdse_helpers/seeding.py)."""
from __future__ import annotations

import ast
from itertools import product
from pathlib import Path

import numpy as np
import pytest

from pvdse_helpers import seeding
from pvdse_helpers.validation import ParameterError

PACKAGE = Path(__file__).resolve().parents[1] / "pvdse_helpers"


def test_no_two_purposes_or_indices_draw_the_same_stream():
    """Every (seed, purpose, index) of a grid gives its own draws, also where an offset
    scheme collides (seed 0's ``+100`` stream is seed 100's own)."""
    keys = list(product(range(4), seeding.PURPOSES, [(), (0,), (1,), (100,)]))
    first = {k: tuple(seeding.rng(k[0], k[1], *k[2]).integers(0, 2 ** 63, 2)) for k in keys}
    assert len(set(first.values())) == len(keys)
    ints = {k: seeding.derive(k[0], k[1], *k[2]) for k in keys}
    assert len(set(ints.values())) == len(keys)


def test_the_same_purpose_and_seed_give_the_same_draw():
    a = seeding.rng(7, "sensor_noise", 3).standard_normal(5)
    b = seeding.rng(7, "sensor_noise", 3).standard_normal(5)
    np.testing.assert_array_equal(a, b)
    assert seeding.derive(7, "check_record") == seeding.derive(7, "check_record")
    assert 0 <= seeding.derive(2 ** 31 - 1, "bootstrap") < 2 ** 63


def test_purpose_codes_are_distinct():
    assert len(set(seeding.PURPOSES.values())) == len(seeding.PURPOSES)


@pytest.mark.parametrize("seed, purpose, index, named", [
    (-1, "sensor_noise", (), "seed"), (True, "sensor_noise", (), "seed"), (1.5, "sensor_noise", (), "seed"),
    (0, "noise", (), "purpose"), (0, "sensor_noise", (-2,), "index"),
])
def test_bad_seeds_purposes_and_indices_are_refused(seed, purpose, index, named):
    with pytest.raises(ParameterError, match=named):
        seeding.rng(seed, purpose, *index)


def _seed_offsets(path: Path) -> list:
    """``(line, text)`` of every sum of a name containing ``seed`` and a number (``seed +
    100``, ``cfg.seed + 7 * i + 1``), and of every list seed (``default_rng([seed, k])``)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out = {}

    def is_seed(n):
        name = n.id if isinstance(n, ast.Name) else n.attr if isinstance(n, ast.Attribute) else ""
        return name == "seed" or name.endswith("_seed")

    def terms(n):
        if isinstance(n, ast.BinOp) and isinstance(n.op, ast.Add):
            return terms(n.left) + terms(n.right)
        return [n]

    for node in ast.walk(tree):
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Add):
            parts = terms(node)
            if any(is_seed(t) for t in parts) and any(
                    isinstance(c, ast.Constant) and isinstance(c.value, int) and not isinstance(c.value, bool)
                    for t in parts for c in ast.walk(t)):
                out.setdefault(node.lineno, ast.unparse(node))     # the outermost sum
        if (isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "default_rng"
                and node.args and isinstance(node.args[0], ast.List)):
            out.setdefault(node.lineno, ast.unparse(node))
    return sorted(out.items())


def test_no_module_derives_a_seed_by_an_offset():
    """Every stream comes from pvdse_helpers.seeding: an offset added to a seed (or a
    list seed) anywhere else is a second, colliding scheme."""
    found = {str(p.relative_to(PACKAGE)): hits for p in sorted(PACKAGE.rglob("*.py"))
             if (hits := _seed_offsets(p))}
    assert not found, found


def test_the_offset_check_can_fail(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("import numpy as np\n"
                 "def a(cfg, i):\n    return cfg.seed + 7 * i + 1\n"
                 "def b(seed):\n    return np.random.default_rng([seed, 7919])\n"
                 "def c(seed, n):\n    return range(seed, seed + n)\n")
    assert [line for line, _ in _seed_offsets(f)] == [3, 5]
