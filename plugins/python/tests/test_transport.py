"""Unit tests of the kit's checks on receipt (cosim_kit.transport), against fake iceoryx2 samples:
every check of the Rust side (protocol/src/receipt.rs) with its failure code and its message, for
data of both roles and for commands. Run by tests/tests/python_kit.rs through cosim-python, or by
hand: ``plugins/python/cosim-python plugins/python/tests/test_transport.py``.
"""

import ctypes
import math
import unittest

import numpy as np

from cosim_kit import wire
from cosim_kit.errors import ParticipantError
from cosim_kit.transport import Ports, check_interface
from cosim_kit.wire import FailCode

TAG = wire.run_tag("unit")


class FakeSample:
    """A received sample: a DataHeader user header, iceoryx2's element count, the payload."""

    def __init__(self, header, n, payload):
        self._header = header
        self.header = type("H", (), {"number_of_elements": n})()
        self._payload = payload  # keeps the buffer alive
        self.payload_ptr = ctypes.addressof(payload)
        self.deleted = False

    def user_header(self):
        return ctypes.pointer(self._header)

    def delete(self):
        self.deleted = True


class FakeSubscriber:
    def __init__(self, *samples):
        self.samples = list(samples)

    def receive(self):
        return self.samples.pop(0) if self.samples else None


def data(values, step=3, tag=TAG, count=None, n=None, ctype=ctypes.c_double):
    """A sample of ``values`` ((k, width) array), tagged ``step``; ``count`` is the header's
    count, ``n`` iceoryx2's element count (both default to k)."""
    a = np.asarray(values)
    buf = (ctype * a.size)(*a.ravel().tolist())
    h = wire.DataHeader(tag, step, 0.0, len(a) if count is None else count)
    return FakeSample(h, len(a) if n is None else n, buf)


def ports():
    p = Ports.__new__(Ports)  # no iceoryx2: only what the checks use
    p.tag = TAG
    return p


class DataChecks(unittest.TestCase):
    def take(self, sample, expected=2, width=3, required=True, dtype=ctypes.c_double):
        return ports()._take(FakeSubscriber(*([sample] if sample else [])), "forces", "dem", 3, width, expected,
                             required=required, dtype=dtype)

    def refused(self, sample, code, message, **kw):
        with self.assertRaises(ParticipantError) as e:
            self.take(sample, **kw)
        self.assertEqual(e.exception.code, code)
        self.assertEqual(str(e.exception), message)

    def test_a_good_sample_is_copied_out_and_released(self):
        s = data([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
        a = self.take(s)
        self.assertTrue(s.deleted)
        np.testing.assert_array_equal(a, [[1, 2, 3], [4, 5, 6]])

    def test_missing_sample_is_missing_data_unless_waiting(self):
        self.refused(None, FailCode.MISSING_DATA,
                     "no forces sample from dem for step 3 (the protocol guarantees it is there)")
        self.assertIsNone(self.take(None, required=False))

    def test_another_runs_tag_is_wrong_step(self):
        self.refused(data([[0.0] * 3] * 2, tag=TAG ^ 1), FailCode.WRONG_STEP,
                     f"forces sample from dem belongs to another run (run tag {TAG ^ 1:#x}, expected {TAG:#x})")

    def test_another_step_is_wrong_step(self):
        self.refused(data([[0.0] * 3] * 2, step=4), FailCode.WRONG_STEP,
                     "forces sample from dem is tagged step 4, expected step 3")

    def test_header_count_against_payload_and_against_the_interface(self):
        # PROTOCOL.md §3 gives both messages word for word.
        self.refused(data([[0.0] * 3] * 2, count=1), FailCode.WRONG_STEP,
                     "forces sample from dem for step 3: the header's count is 1, but the payload holds 2 "
                     "elements; 2 expected (one per interface node)")
        self.refused(data([[0.0] * 3] * 3), FailCode.WRONG_STEP,
                     "forces sample from dem for step 3: 3 elements, expected 2 (one per interface node)")

    def test_non_finite_values_name_the_element(self):
        # The value as Rust's Display writes it (protocol/src/error.rs).
        self.refused(data([[0.0, 0.0, 0.0], [1.0, math.nan, 0.0]]), FailCode.NON_FINITE,
                     "forces from dem for step 3: element 1 is not finite (NaN)")
        self.refused(data([[0.0, -math.inf, 0.0], [0.0, 0.0, 0.0]]), FailCode.NON_FINITE,
                     "forces from dem for step 3: element 0 is not finite (-inf)")

    def test_triangles_are_integers_and_need_no_finiteness(self):
        t = self.take(data([[0, 1, 2]], ctype=ctypes.c_uint32), expected=None, dtype=ctypes.c_uint32)
        np.testing.assert_array_equal(t, [[0, 1, 2]])

    def test_a_triangle_index_past_the_nodes_is_a_protocol_violation(self):
        check_interface(3, np.array([[0, 1, 2]]))
        with self.assertRaises(ParticipantError) as e:
            check_interface(3, np.array([[0, 1, 2], [1, 3, 2]]))
        self.assertEqual(e.exception.code, FailCode.PROTOCOL)
        self.assertEqual(str(e.exception), "protocol violation: interface triangle refers to node 3, "
                                           "but the interface has only 3 nodes")


class CommandChecks(unittest.TestCase):
    def command(self, kind=wire.STEP, tag=TAG):
        c = wire.Command()
        c.kind, c.run_tag, c.step = kind, tag, 7
        p = ports()
        s = FakeSample(wire.DataHeader(), 1, c)
        p.control = FakeSubscriber(s)
        return p, s

    def test_a_command_is_copied_out(self):
        p, s = self.command()
        c = p._take_command()
        self.assertTrue(s.deleted)
        self.assertEqual((c.kind, c.step), (wire.STEP, 7))

    def test_another_runs_command_and_an_unknown_kind_are_protocol_violations(self):
        p, _ = self.command(tag=TAG ^ 2)
        with self.assertRaises(ParticipantError) as e:
            p._take_command()
        self.assertEqual(e.exception.code, FailCode.PROTOCOL)
        self.assertEqual(str(e.exception), f"protocol violation: command for another run (tag {TAG ^ 2:#x}, "
                                           f"expected {TAG:#x})")
        p, _ = self.command(kind=9)
        with self.assertRaises(ParticipantError) as e:
            p._take_command()
        self.assertEqual(e.exception.code, FailCode.PROTOCOL)
        self.assertEqual(str(e.exception), "protocol violation: unknown command kind 9")


if __name__ == "__main__":
    unittest.main(verbosity=2)
