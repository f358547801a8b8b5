"""tubedem.run.shared_packing without an engine: which scenes share a bed, and what a finished packing must hold."""
import pytest

from helpers import SMALL_SCENE
from tubedem.errors import RunDirError
from tubedem.run.shared_packing import packing_key, reuse_packing


def test_scenes_that_differ_in_the_piston_and_output_share_a_bed():
    base = packing_key(SMALL_SCENE)
    assert packing_key(SMALL_SCENE.replace('name = "small"', 'name = "other"')) == base
    assert packing_key(SMALL_SCENE.replace("fit_frames = 2", "fit_frames = 3")) == base
    assert packing_key(SMALL_SCENE + '\n[numerics]\nengine = "lammps"\n') == base
    assert packing_key(SMALL_SCENE.replace("seed = 15485863", "seed = 15486863")) != base
    assert packing_key(SMALL_SCENE.replace("tube_wall = 0.3", "tube_wall = 0.5")) != base


def test_a_folder_without_a_finished_packing_is_refused(tmp_path):
    with pytest.raises(RunDirError, match="no finished packing"):
        reuse_packing(tmp_path, tmp_path / "run", SMALL_SCENE, lambda n: 1)
