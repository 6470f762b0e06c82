"""Bitset states (lazytamp.planner.classical.state)."""

from __future__ import annotations

import numpy as np

from lazytamp.planner.classical.state import facts_of, holds, num_bytes, state_from_facts, to_bytes


def test_round_trip_and_membership():
    facts = [0, 3, 64, 200, 1000]
    s = state_from_facts(facts)
    assert list(facts_of(s)) == facts
    assert holds(s, 64) and not holds(s, 65)
    assert state_from_facts(reversed(facts)) == s
    assert hash(s) == hash(state_from_facts(facts))


def test_packed_bytes_are_little_endian_bits():
    s = state_from_facts([0, 9, 15])
    b = to_bytes(s, num_bytes(16))
    assert b.dtype == np.uint8 and list(b) == [0b00000001, 0b10000010]
    bits = np.unpackbits(b, bitorder="little")
    assert list(np.flatnonzero(bits)) == [0, 9, 15]
