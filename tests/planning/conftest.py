"""Grid-search test fixtures: the MovingAI files (a subset vendored in ``tests/data/movingai``, the
full set in a ``shared`` folder beside the checkout or above it), deterministic samples and an independent
move checker."""

import itertools
from pathlib import Path

import numpy as np

import pytest

def _full_set() -> Path:
    """``shared/data/movingai`` in the nearest folder above the checkout that has one."""
    for folder in Path(__file__).resolve().parents[2:]:
        if (folder / "shared" / "data" / "movingai").is_dir():
            return folder / "shared" / "data" / "movingai"
    return Path(__file__).resolve().parents[3] / "shared" / "data" / "movingai"


MOVINGAI = _full_set()
VENDORED = Path(__file__).resolve().parents[1] / "data" / "movingai"


def find_movingai(name: str) -> Path:
    """The MovingAI file ``name`` (e.g. ``"2d/arena.map"``): vendored, else from the full set, else skip."""
    for folder in (VENDORED, MOVINGAI):
        if (folder / name).is_file():
            return folder / name
    pytest.skip(f"MovingAI file {name} is not vendored and the full set is not at {MOVINGAI.resolve()}")


@pytest.fixture(scope="session")
def movingai_file():
    return find_movingai


def even_sample(count: int, size: int) -> np.ndarray:
    """``size`` indices spread evenly over ``range(count)`` (all of them when count <= size)."""
    if count <= size:
        return np.arange(count)
    return np.unique(np.linspace(0, count - 1, size).round().astype(int))


def legal_moves_cost(occupied: np.ndarray, cells: np.ndarray, corner_cutting: bool = False) -> float:
    """Cost of a cell path, asserting each move is a legal king move (bounding box free unless cutting)."""
    steps = np.diff(cells, axis=0)
    assert np.all(np.abs(steps) <= 1) and np.all(np.any(steps != 0, axis=1))
    assert not occupied[tuple(cells.T)].any()
    if not corner_cutting:
        for corner in itertools.product((0, 1), repeat=cells.shape[1]):  # every cell of each bounding box
            inside = cells[:-1] + steps * np.array(corner)
            assert not occupied[tuple(inside.T)].any(), f"a move cuts a corner (box offset {corner})"
    return float(np.sum(np.sqrt(np.sum(steps != 0, axis=1))))


@pytest.fixture(scope="session")
def sample():
    return even_sample


@pytest.fixture(scope="session")
def path_cost():
    return legal_moves_cost
