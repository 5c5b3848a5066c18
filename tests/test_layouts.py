"""The named layouts of the state and control arrays: contiguous fields, fixed offsets first."""
from __future__ import annotations

import numpy as np
import pytest

from uwscene import layouts
from uwscene.layouts import ControlLayout, EntityState, StateLayout


@pytest.mark.parametrize("lay", [StateLayout(0), StateLayout(5), ControlLayout(0, 0), ControlLayout(3, 8)])
def test_fields_tile_the_array(lay):
    stops = [0] + [s.stop for s in lay.slices.values()]
    assert [s.start for s in lay.slices.values()] == stops[:-1] and stops[-1] == lay.size


def test_sizes_and_fixed_offsets():
    nj, n = 5, 8
    assert StateLayout(nj).size == 22 + 3 * nj and StateLayout(nj).control_size == 22 + 2 * nj
    assert ControlLayout(nj, n).size == 30 + 2 * nj + 2 * n
    assert (layouts.POSITION, layouts.QUATERNION_XYZW, layouts.V_BODY, layouts.W_BODY, layouts.RPY,
            layouts.V_WORLD, layouts.W_WORLD, layouts.JOINTS) == (0, 3, 7, 10, 13, 16, 19, 22)
    assert layouts.W_BODY == layouts.V_BODY + 3           # the body twist is one block of 6
    assert (layouts.WRENCH_DEMAND, layouts.POSITION_SETPOINT, layouts.POSITION_ERROR,
            layouts.VELOCITY_SETPOINT, layouts.BODY_WRENCH, layouts.CONTROL_JOINTS) == (0, 6, 12, 18, 24, 30)
    with pytest.raises(ValueError, match="follows the counted field 'q'"):
        StateLayout.offset("effort")


def test_pack_and_entity_state_views():
    lay = StateLayout(2)
    s = lay.pack(position=(1, 2, 3), q=(0.5, -0.5), effort=7.0)
    np.testing.assert_array_equal(s, [1, 2, 3] + [0] * 19 + [0.5, -0.5, 0, 0, 7, 7])
    st = EntityState.of(s, ("a", "b"), np.array([1.0, 2.0]))
    s[0] = 9.0
    assert st.position[0] == 9.0 and list(st.q) == [0.5, -0.5]       # views, not copies
    with pytest.raises(KeyError, match="expected position, quaternion_xyzw"):
        lay.pack(pos=(1, 2, 3))
