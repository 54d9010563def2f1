"""Messages: typed payloads, linking, read checks, recorders, vectorised groups."""

import numpy as np
import pytest

from mbsim import (
    FrameStateMsg,
    InMsg,
    MessageError,
    MessageGroup,
    Model,
    NotWrittenError,
    ScalarJointStateMsg,
    ScalarJointStateMsgPayload,
    Simulation,
    SingleActuatorMsg,
    UnlinkedInputError,
)


class Reader(Model):
    def __init__(self, name="reader", optional=False):
        super().__init__(name)
        self.state_in_msg = InMsg(ScalarJointStateMsg, self, "state_in_msg", optional=optional,
                                  default={"state": 7.0} if optional else None)
        self.seen = []

    def update(self, t):
        self.seen.append(float(self.state_in_msg.read().state))


def test_write_read_and_payload_views():
    msg = FrameStateMsg("hub")
    assert not msg.is_written() and np.isnan(msg.time)
    msg.write(time=1.5, r_BN_N=[1, 2, 3], sigma_BN=[0.1, 0, 0])
    assert msg.time == 1.5
    np.testing.assert_array_equal(msg.payload.r_BN_N, [1, 2, 3])
    np.testing.assert_array_equal(msg.payload.v_BN_N, [0, 0, 0])
    inp = InMsg(FrameStateMsg, None, "x_in_msg")
    inp.subscribe_to(msg)
    assert inp.read() is msg.payload  # reading is free: the writer's own views


def test_standalone_payload_as_in_listing_2():
    msg = ScalarJointStateMsg()
    payload = ScalarJointStateMsgPayload()
    payload.state = 0.3
    msg.write(payload, 0.0)
    assert float(msg.payload.state) == 0.3


def test_subscribe_unsubscribe_relink():
    a, b = ScalarJointStateMsg("a"), ScalarJointStateMsg("b")
    a.write(state=1.0)
    b.write(state=2.0)
    reader = Reader()
    assert not reader.state_in_msg.is_linked()
    reader.state_in_msg.subscribe_to(a)
    assert reader.state_in_msg.is_linked() and float(reader.state_in_msg.read().state) == 1.0
    reader.state_in_msg.subscribe_to(b)
    assert float(reader.state_in_msg.read().state) == 2.0
    reader.state_in_msg.unsubscribe()
    assert not reader.state_in_msg.is_linked()
    with pytest.raises(UnlinkedInputError, match="reader.state_in_msg"):
        reader.state_in_msg.read()


def test_type_mismatch_names_both():
    reader = Reader()
    with pytest.raises(MessageError, match="ScalarJointStateMsg.*SingleActuatorMsg"):
        reader.state_in_msg.subscribe_to(SingleActuatorMsg("cmd"))


def test_unlinked_required_input_fails_at_initialize():
    sim = Simulation()
    sim.add_task("fsw", 0.1)
    sim.add_model_to_task("fsw", Reader("pid"))
    with pytest.raises(UnlinkedInputError, match=r"pid\.state_in_msg \(ScalarJointStateMsg\)"):
        sim.initialize()


def test_optional_input_reads_its_default():
    sim = Simulation()
    sim.add_task("fsw", 1.0)
    reader = Reader(optional=True)
    sim.add_model_to_task("fsw", reader)
    sim.run(2.0)
    assert reader.seen == [7.0, 7.0, 7.0]


def test_linked_but_never_written_names_reader_and_message():
    reader = Reader("ctrl")
    reader.state_in_msg.subscribe_to(ScalarJointStateMsg("theta"))
    sim = Simulation()
    sim.add_task("fsw", 1.0)
    sim.add_model_to_task("fsw", reader)
    with pytest.raises(NotWrittenError, match="ctrl.state_in_msg.*'theta'"):
        sim.run(0.0)


@pytest.mark.parametrize("kwargs, match", [
    ({"r_BN_N": [1, 2]}, r"r_BN_N: expected shape \(3,\)"),
    ({"v_BN_N": [np.nan, 0, 0]}, "v_BN_N: non-finite"),
    ({"r_BN": [0, 0, 0]}, "no field 'r_BN'.*r_BN_N"),
])
def test_bad_writes_are_rejected_naming_message_and_field(kwargs, match):
    msg = FrameStateMsg("hub_state")
    with pytest.raises(MessageError, match=match):
        msg.write(time=0.0, **kwargs)
    assert not msg.is_written()


def test_recorder_every_write_and_field_shapes():
    msg = FrameStateMsg()
    rec = msg.recorder()
    for k in range(5):
        msg.write(time=0.1 * k, r_BN_N=[k, 0, 0])
    assert rec.times.shape == (5,)
    np.testing.assert_allclose(rec.times, 0.1 * np.arange(5))
    assert rec.r_BN_N.shape == (5, 3) and rec.sigma_BN.shape == (5, 3)
    np.testing.assert_array_equal(rec.r_BN_N[:, 0], np.arange(5))


def test_recorder_in_task_samples_at_task_rate():
    msg = ScalarJointStateMsg()
    msg.write(state=1.0, time=0.0)
    rec = msg.recorder()
    sim = Simulation()
    sim.add_task("log", 0.5)
    sim.add_model_to_task("log", rec)
    sim.run(2.0)
    np.testing.assert_array_equal(rec.times, [0.0, 0.5, 1.0, 1.5, 2.0])
    assert rec.state.shape == (5,)


def test_message_group_gathers_and_scatters_many_messages():
    msgs = [FrameStateMsg(f"b{i}") for i in range(7)]
    group = MessageGroup("r_BN_N", msgs)
    values = np.arange(21.0).reshape(7, 3)
    group.scatter(values, 3.0)
    assert all(m.time == 3.0 for m in msgs)
    np.testing.assert_array_equal(msgs[4].payload.r_BN_N, values[4])
    np.testing.assert_array_equal(group.gather(), values)
    whole = MessageGroup("*", msgs)
    assert whole.gather().shape == (7, 12)
    np.testing.assert_array_equal(whole.gather()[:, :3], values)


def test_a_message_larger_than_an_arena_block_does_not_overlap_others():
    from mbsim.messages import _ARENA, Field, Message

    class Big(Message):
        fields = (Field("values", (_ARENA.BLOCK_SIZE + 10,), "-"),)

    big = Big("big")
    big.write(time=1.0, values=np.full(_ARENA.BLOCK_SIZE + 10, 7.0))
    small = [ScalarJointStateMsg(f"s{i}") for i in range(50)]
    for i, msg in enumerate(small):
        msg.write(time=2.0, state=float(i))
    assert np.all(big.payload.values == 7.0) and big.time == 1.0
    assert [float(m.payload.state) for m in small] == list(range(50))


def test_arena_reuses_slots_block_by_block():
    """Freed slots are reused in the current block first, so the slots of one
    simulation lie in one block (compiled programs fuse only such models); a
    block at least half free is taken up again when the current one is full."""
    from mbsim.arena import _Arena

    arena = _Arena()
    arena.BLOCK_SIZE = 100
    first = [arena.allocate(10) for _ in range(10)]  # block 0, full
    second = [arena.allocate(10) for _ in range(3)]  # block 1
    for block, offset in first[:6]:
        arena.release(block, offset, 10)
    more = [arena.allocate(10) for _ in range(7)]  # block 1 goes on, to its end
    assert {b for b, _ in first} == {0} and {b for b, _ in second + more} == {1}
    again = [arena.allocate(10) for _ in range(6)]  # block 0's six freed slots
    assert sorted(again) == sorted(first[:6]) and len(arena.blocks) == 2
    assert arena.allocate(10)[0] == 2  # no block is half free: a new one
    big = arena.allocate(150)  # larger than a block: a block of its own, reused
    arena.release(*big, 150)
    assert arena.allocate(150) == big and len(arena.blocks) == 4
