"""The wire format carries plain data only, and never runs code when decoding."""

from fractions import Fraction

import numpy as np
import pytest

from rlcourse.grading import wire


@pytest.mark.parametrize(
    "value",
    [
        1,
        -(2**60),
        0.1,
        float("nan"),
        float("inf"),
        True,
        None,
        "s",
        Fraction(1, 3),
        (1, 2.5),
        [1, [2]],
        np.zeros((2, 3), dtype=np.float32),
        np.array(3 + 4j),
        np.int64(7),
    ],
)
def test_round_trip(value):
    back = wire.from_plain(wire.loads(wire.dumps({"v": wire.to_plain(value)}))["v"])
    if isinstance(value, (np.ndarray, np.generic)):
        assert isinstance(back, np.ndarray) and back.dtype == np.asarray(value).dtype
        assert back.shape == np.shape(value)  # a numpy scalar comes back 0-d, not as shape (1,)
        np.testing.assert_array_equal(back, value)
    elif isinstance(value, float) and value != value:
        assert back != back
    else:
        assert back == value and type(back) is type(value)


def test_dict_of_arrays():
    back = wire.from_plain(wire.to_plain({"a": np.arange(3), "b": (1, "x")}))
    assert back["b"] == (1, "x") and back["a"].tolist() == [0, 1, 2]


def test_ndarray_subclass_arrives_as_a_plain_array():
    class Sneaky(np.ndarray):
        def __eq__(self, other):
            return True

    back = wire.from_plain(wire.to_plain(np.arange(3).view(Sneaky)))
    assert type(back) is np.ndarray and not np.array_equal(back, [9, 9, 9])


@pytest.mark.parametrize("value", [object(), np.array(["a"]), np.array([object()]), {1: 2}, lambda: 0])
def test_non_plain_values_are_refused(value):
    with pytest.raises(wire.WireError):
        wire.to_plain(value)


def test_a_huge_header_is_refused_before_it_is_parsed():
    # the review: 60 MB of floats in a JSON list grew the checker by ~0.9 GB once parsed
    frame = wire.dumps({"value": wire.to_plain([0.5] * 2_000_000)})
    with pytest.raises(wire.WireError, match="return large data as a numpy array"):
        wire.loads(frame)
    big = wire.loads(wire.dumps({"value": wire.to_plain(np.zeros(2_000_000))}))  # the same data as an array
    assert wire.from_plain(big["value"]).shape == (2_000_000,)


@pytest.mark.parametrize(
    "data",
    [
        {"__int__": "9" * 5000},
        {"__fraction__": ["1" * 5000, "3"]},
        {"__fraction__": ["1", "0"]},
        {"__int__": ["1"]},
        {"__fraction__": [1]},
    ],
)
def test_a_number_that_cannot_be_read_is_the_senders_error(data):
    # the third review: a 301 030-digit Fraction sent by a student made the check report "the check itself failed"
    with pytest.raises(wire.WireError, match="a number that cannot be read"):
        wire.from_plain(data)
