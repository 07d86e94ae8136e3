"""Tests of the viz scene's URDF input: a log's urdf_xml goes through the URDF guard."""

from pathlib import Path

import numpy as np
import pytest
from _viz_data import ARM_URDF, short_log

from exo_vsa.exceptions import URDFError
from exo_vsa.viz import LiveViewer, RobotScene, write_html_replay


def log_naming_mesh(mesh: Path) -> dict:
    """The short test log, its urdf_xml given a visual mesh at ``mesh``."""
    log = dict(short_log())
    xml = str(log["urdf_xml"].item())
    visual = f'<visual><geometry><mesh filename="{mesh}"/></geometry></visual>'
    first_link_end = xml.index("</link>")
    log["urdf_xml"] = np.array(xml[:first_link_end] + visual + xml[first_link_end:])
    return log


@pytest.fixture
def secret(tmp_path: Path) -> Path:
    """A mesh file that no allowed root holds."""
    path = tmp_path / "elsewhere" / "secret.stl"
    path.parent.mkdir()
    path.write_text("solid secret\nendsolid secret\n")
    return path


def test_html_replay_refuses_a_logged_mesh_outside_the_roots(tmp_path, secret):
    """write_html_replay with the log's urdf_xml refuses a mesh outside the roots; no page."""
    out = tmp_path / "replay.html"
    with pytest.raises(URDFError, match="outside the allowed roots"):
        write_html_replay(out, None, log_naming_mesh(secret))
    assert not out.exists()


def test_viewer_refuses_a_logged_mesh_before_starting_a_server(secret):
    """LiveViewer and RobotScene refuse the same URDF (the guard runs before any server)."""
    xml = str(log_naming_mesh(secret)["urdf_xml"].item())
    with pytest.raises(URDFError, match="outside the allowed roots"):
        LiveViewer(xml, quiet=True)
    with pytest.raises(URDFError, match="outside the allowed roots"):
        RobotScene(xml)


def test_scene_accepts_the_mesh_inside_a_package_dir(secret):
    """The same mesh is accepted once its folder is an allowed root (the guard's rule)."""
    xml = str(log_naming_mesh(secret)["urdf_xml"].item())
    with pytest.raises(URDFError) as info:
        RobotScene(xml, package_dirs=[secret.parent])
    assert "allowed roots" not in str(info.value)  # refused later by Pinocchio (not a real STL)


def test_scene_refuses_a_structurally_broken_urdf_file(tmp_path):
    """A URDF file with a joint naming a missing link is refused by the guard, naming it."""
    broken = tmp_path / "arm.urdf"
    text = ARM_URDF.read_text()
    broken.write_text(text.replace('<child link="', '<child link="ghost_', 1))
    with pytest.raises(URDFError, match="is not a <link>"):
        RobotScene(broken)
