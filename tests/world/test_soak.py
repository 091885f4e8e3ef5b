"""A swab soaks up the blood it lies on: its stain map over its own texture."""

import numpy as np
import pytest

from synthsurg.world.blood import Bleed, BloodMap
from synthsurg.world.soak import COTTON, SOAK_TEXELS, at_texels, soak_sample, stain
from synthsurg.world.tools import GAUZE, GAUZE_GRID, GAUZE_MM, ToolPass, tool_mesh
from tests.world.test_timeline import SIZE_MM, plane_world

S = SOAK_TEXELS
CENTRES = (np.arange(S) + 0.5) / S  # texel centres in uv


def test_at_texels_is_the_grids_bilinear_at_the_texel_centres():
    # a linear function of the grid's row and column, which bilinear interpolation reproduces exactly
    rows, cols = np.meshgrid(np.arange(5.0), np.arange(5.0), indexing="ij")
    got = at_texels((10 * rows + 3 * cols).reshape(-1, 1), 5).reshape(S, S)
    f = CENTRES * 4  # texel centre -> grid coordinate
    assert got == pytest.approx(10 * f[:, None] + 3 * f[None, :], abs=1e-12)


def test_a_laid_swab_samples_the_blood_under_it_and_a_hanging_one_none():
    def rest(x, y):  # the tissue here has slid 2 mm along +x since rest
        return np.column_stack([x - 2.0, y])

    def left_of_zero(x, y):  # blood over rest x < 0
        return (x < 0).astype(np.float32)

    swab = tool_mesh(GAUZE, 2.5).vertices_mm  # laid flat, centred at the origin (rows along y, columns along x)
    got = soak_sample(swab, GAUZE_GRID, True, rest, left_of_zero)
    x_now = (CENTRES - 0.5) * GAUZE_MM  # each texel column's x now (the swab's grid is regular)
    assert np.array_equal(got, np.broadcast_to((x_now - 2.0 < 0).astype(np.float32), (S, S)))
    assert np.array_equal(soak_sample(swab, GAUZE_GRID, False, rest, left_of_zero), np.zeros((S, S)))


def test_the_stain_is_the_most_blood_each_texel_lay_on_wicked_into_the_cotton():
    assert np.array_equal(stain([]), np.zeros((S, S), np.float32))
    half = np.zeros((S, S), np.float32)
    half[:, :S // 2] = 1
    other = np.zeros((S, S), np.float32)
    other[:S // 2] = 0.25
    got = stain([half, other])
    assert got[:, :S // 2 - 8] == pytest.approx(1.0)  # soaked through, away from the edge
    assert got[S // 2 + 8:, S // 2 + 8:] == pytest.approx(0.0)  # never on blood
    # a quarter covered: blotted twice as dark, as readily as the cotton there takes blood up
    assert got[:S // 2 - 8, S // 2 + 8:] == pytest.approx(0.5 * COTTON[:S // 2 - 8, S // 2 + 8:])
    assert 0 < got[S // 2 + 8, S // 2] < 1  # the edge is wicked: neither dry nor soaked through


def swab_over_a_pool():
    """The plane world (breathing: full breath at 1 s, slid 1 mm along +x) with a swab laid from 0.5 to 1.5 s
    at the middle of a pass over x from -10 to 10, and a 5 mm pool at the rest origin from the start."""
    swab = ToolPass(GAUZE, 0.0, 2.0, (-10.0, 0.0, 20.0), (10.0, 0.0, 20.0), (0.0, 0.0, 1.0), 0.05, 1.0)
    pool = Bleed(0.0, 0.0, 0.0, 1.0e4, 5.0, 1.0, (1.0, 0.0), 100.0)
    return plane_world(tool_meshes=(tool_mesh(GAUZE, 2.5),), passes=(swab,),
                       blood=BloodMap((pool,), SIZE_MM, 100, np.zeros((100, 100))))


def test_a_laid_swab_turns_red_over_the_pool_and_stays_red_once_lifted():
    world = swab_over_a_pool()
    swab = world.passes[0]
    assert world.gauze_soak(0.0).max() == 0  # the swab is still far above the tissue
    at_dwell = world.gauze_soak(1.0)
    tip = swab.tip(1.0, lambda x, y: world.surface_z(x, y, 1.0))
    # the laid swab is the flat square round the tip (not turned: the shaft is vertical); the pool's centre has
    # moved to (1, 0) with the tissue
    j, i = (np.floor(((np.array([1.0, 0.0]) - tip[:2]) / GAUZE_MM + 0.5) * S)).astype(int)
    assert at_dwell[i, j] == 1.0
    assert at_dwell[0, 0] == 0 and at_dwell[-1, -1] == 0  # its corners lie 11 mm and more off the pool's edge
    lifted = world.gauze_soak(3.0)  # the pass is over: the swab keeps what it soaked
    assert np.all(lifted >= at_dwell - 1e-6) and np.array_equal(lifted, world.gauze_soak(5.0))
    assert np.all(world.gauze_soak(1.5) >= at_dwell - 1e-6)


def test_the_stain_of_a_time_does_not_depend_on_the_frames_before_it():
    visited = swab_over_a_pool()
    for t in (1.7, 0.3, 1.4):
        visited.gauze_soak(t)
    assert np.array_equal(visited.gauze_soak(1.2), swab_over_a_pool().gauze_soak(1.2))


def test_no_stain_without_bleeding_or_for_the_geometry_pass():
    world = swab_over_a_pool()
    assert world.state(25).soak.shape == (S, S) and world.state(25, blood=False).soak is None
    assert plane_world(tool_meshes=world.tool_meshes, passes=world.passes).gauze_soak(1.0) is None


def test_each_swab_has_its_block_of_the_stain_map_in_tool_order():
    """Two swabs: the first laid on the pool from 0.5 to 1.5 s, the second laid 40 mm off it later; the map holds
    the first's stain in its first block and nothing in the second's."""
    import dataclasses

    world = swab_over_a_pool()
    first = world.passes[0]
    second = dataclasses.replace(first, start_s=2.0, entry_mm=(30.0, 40.0, 20.0), exit_mm=(50.0, 40.0, 20.0))
    both = dataclasses.replace(world, tool_meshes=world.tool_meshes * 2, passes=(first, second))
    stains = both.gauze_soak(4.5)
    assert stains.shape == (S, 2 * S)
    assert np.array_equal(stains[:, :S], world.gauze_soak(4.5)) and stains[:, :S].max() == 1
    assert stains[:, S:].max() == 0
