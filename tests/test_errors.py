import numpy as np
import pytest

from flatpilot.errors import FileFormatError, InvalidInput, check_array, check_positive


def test_check_array_names_the_argument_and_the_problem():
    with pytest.raises(InvalidInput, match=r"^position: expected shape \(3,\), got \(2,\)"):
        check_array("position", [1.0, 2.0], shape=(3,))
    with pytest.raises(InvalidInput, match="position: must be finite"):
        check_array("position", [1.0, np.inf, 0.0], shape=(3,))
    with pytest.raises(InvalidInput, match="position: expected an array"):
        check_array("position", ["a", "b"], shape=(2,))
    assert check_array("x", [[1, 2, 3]], shape=(None, 3)).dtype == float
    assert check_array("x", 2.0, shape=()).shape == ()


def test_errors_subclass_their_builtin_meaning():
    assert issubclass(InvalidInput, ValueError)
    err = FileFormatError("map.txt", "expected 'height H'", line=2)
    assert str(err) == "map.txt:2: expected 'height H'" and err.line == 2


@pytest.mark.parametrize("bad", [0, -1.0, np.nan, "x", None])
def test_check_positive_rejects(bad):
    with pytest.raises(InvalidInput, match="dt"):
        check_positive("dt", bad)
