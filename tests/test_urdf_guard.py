"""Tests of exo_vsa.robot.urdf_guard: every refused input, with its message."""

from __future__ import annotations

from pathlib import Path

import pytest

from exo_vsa.exceptions import URDFError
from exo_vsa.robot import default_urdf_path, load_exoskeleton
from exo_vsa.robot.urdf_guard import MAX_JOINTS, MAX_URDF_BYTES, MAX_XML_DEPTH, check_urdf

INERTIAL = (
    '<inertial><origin xyz="0 0 -0.1"/><mass value="{mass}"/>'
    '<inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial>'
)


def arm_urdf(
    mass: str = "1.0",
    ixx: str = "0.01",
    iyy: str = "0.01",
    izz: str = "0.001",
    axis: str = "0 1 0",
    lower: str = "-1",
    upper: str = "1",
    effort: str = "10",
    velocity: str = "2",
    joint_type: str = "revolute",
    transmission_joint: str | None = None,
    mesh: str | None = None,
    head: str = "",
) -> str:
    """A two-link arm URDF with one field to spoil."""
    visual = ""
    if mesh is not None:
        visual = f'<visual><geometry><mesh filename="{mesh}"/></geometry></visual>'
    inertial = INERTIAL.format(mass=mass, ixx=ixx, iyy=iyy, izz=izz)
    transmission = ""
    if transmission_joint is not None:
        transmission = (
            f'<transmission name="t1"><joint name="{transmission_joint}"/>'
            '<actuator name="a1"/></transmission>'
        )
    return (
        f'{head}<robot name="arm"><link name="base"/>'
        f'<link name="link1">{inertial}{visual}</link>'
        f'<joint name="joint1" type="{joint_type}"><parent link="base"/><child link="link1"/>'
        f'<axis xyz="{axis}"/>'
        f'<limit lower="{lower}" upper="{upper}" effort="{effort}" velocity="{velocity}"/>'
        f"</joint>{transmission}</robot>"
    )


def refused(text: str, match: str, **kwargs) -> URDFError:
    """Assert that check_urdf refuses ``text`` with a message matching ``match``."""
    with pytest.raises(URDFError, match=match) as info:
        check_urdf(text, **kwargs)
    return info.value


def test_valid_arm_passes():
    """The unspoiled template and the shipped exoskeleton pass the guard."""
    assert check_urdf(arm_urdf()).joint_types == {"joint1": "revolute"}
    path = default_urdf_path()
    checked = check_urdf(path.read_text(), path)
    assert [t.joint for t in checked.transmissions][:2] == [
        "shoulder_abduction",
        "shoulder_flexion",
    ]


def test_doctype_refused():
    """A DOCTYPE (DTD) is refused before parsing."""
    refused(arm_urdf(head='<!DOCTYPE robot SYSTEM "http://evil/x.dtd">'), "DOCTYPE/ENTITY")


def test_billion_laughs_refused():
    """Entity declarations (billion laughs, XXE) are refused."""
    head = '<!DOCTYPE r [<!ENTITY lol "lol"><!ENTITY lol2 "&lol;&lol;&lol;">]>'
    refused(arm_urdf(head=head), "DOCTYPE/ENTITY")


def test_external_entity_refused():
    """An external entity reading a local file (XXE) is refused."""
    head = '<!DOCTYPE r [<!ENTITY xxe SYSTEM "file:///etc/passwd">]>'
    refused(arm_urdf(head=head).replace('name="arm"', 'name="&xxe;"'), "DOCTYPE/ENTITY")


def test_oversized_file_refused():
    """A file above the size bound is refused."""
    text = arm_urdf().replace("</robot>", "<!--" + "x" * MAX_URDF_BYTES + "--></robot>")
    refused(text, "above the .* bound")


def test_deep_nesting_refused():
    """Nesting deeper than the depth bound is refused."""
    deep = "<a>" * (MAX_XML_DEPTH + 1) + "</a>" * (MAX_XML_DEPTH + 1)
    refused(arm_urdf().replace("</robot>", deep + "</robot>"), "nesting depth")


def test_broken_xml_not_recovered():
    """A truncated file is a syntax error, never recovered into a smaller model."""
    text = arm_urdf()
    refused(text[: len(text) // 2], "XML syntax error, not recovered")


def test_non_robot_root_refused():
    """The root element must be <robot>."""
    refused("<sdf/>", "expected <robot>")


def test_zero_mass_refused():
    """A zero mass is refused, naming the link."""
    refused(arm_urdf(mass="0"), r"link 'link1': mass = 0.0 kg must be > 0 \(it carries")


def test_declared_massless_link_accepted():
    """Mass 0 with an all-zero tensor (a frame link, as in UR5's ee_link) is accepted."""
    check_urdf(arm_urdf(mass="0", ixx="0", iyy="0", izz="0"))


def test_negative_mass_refused():
    """A negative mass is refused, naming the link."""
    refused(arm_urdf(mass="-2"), r"link 'link1': mass = -2.0 kg must be > 0")


def test_nan_mass_refused():
    """A non-finite mass is refused, naming the link."""
    refused(arm_urdf(mass="nan"), r"link 'link1': mass = 'nan' must be finite")


def test_inertia_not_positive_definite_refused():
    """An inertia with a zero principal moment is refused."""
    refused(arm_urdf(izz="0"), r"link 'link1': inertia is not positive definite")


def test_inertia_triangle_inequality_refused():
    """Principal moments breaking I1 + I2 >= I3 are refused."""
    refused(arm_urdf(ixx="0.01", iyy="0.01", izz="0.05"), "link 'link1': .*triangle inequality")


def test_zero_axis_refused():
    """A zero joint axis is refused, naming the joint."""
    refused(arm_urdf(axis="0 0 0"), r"joint 'joint1': axis = \[0.0, 0.0, 0.0\] is zero")


def test_nan_axis_refused():
    """A non-finite joint axis is refused, naming the joint."""
    refused(arm_urdf(axis="0 nan 0"), r"joint 'joint1': axis = '0 nan 0' must be 3 finite")


def test_lower_above_upper_refused():
    """A lower limit above the upper limit is refused."""
    refused(arm_urdf(lower="1", upper="-1"), r"joint 'joint1': lower limit 1.0 is above upper")


def test_non_positive_effort_refused():
    """A zero effort limit is refused."""
    refused(arm_urdf(effort="0"), r"joint 'joint1': effort limit = 0.0 must be > 0")


def test_non_positive_velocity_refused():
    """A negative velocity limit is refused."""
    refused(arm_urdf(velocity="-1"), r"joint 'joint1': velocity limit = -1.0 must be > 0")


def test_actuated_joint_not_revolute_refused():
    """A transmission on a prismatic joint is refused, naming joint and transmission."""
    text = arm_urdf(joint_type="prismatic", transmission_joint="joint1")
    refused(text, r"joint 'joint1': is actuated by transmission 't1' but is prismatic")


def test_transmission_missing_joint_refused():
    """A transmission naming a joint that does not exist is refused."""
    refused(
        arm_urdf(transmission_joint="ghost"),
        r"transmission 't1': names joint 'ghost' that does not exist",
    )


def test_absolute_mesh_outside_roots_refused(tmp_path: Path):
    """An absolute mesh path outside the URDF's package folder is refused."""
    urdf = tmp_path / "robot" / "arm.urdf"
    urdf.parent.mkdir()
    refused(
        arm_urdf(mesh="/etc/passwd"),
        r"link 'link1': mesh '/etc/passwd' is outside the allowed roots",
        urdf_path=urdf,
    )


def test_relative_mesh_escaping_refused(tmp_path: Path):
    """A relative mesh path climbing out of the package folder is refused."""
    urdf = tmp_path / "robot" / "arm.urdf"
    urdf.parent.mkdir()
    refused(arm_urdf(mesh="../../secret.stl"), "outside the allowed roots", urdf_path=urdf)


def test_package_mesh_escaping_refused():
    """A package:// URI climbing out with '..' is refused."""
    refused(arm_urdf(mesh="package://pkg/../../etc/x.stl"), "escapes its package")


def test_network_mesh_refused():
    """A mesh fetched over the network is refused."""
    refused(arm_urdf(mesh="http://example.com/x.stl"), r"only package://, file:// or paths")


def test_mesh_inside_roots_accepted(tmp_path: Path):
    """Meshes inside the package folder or a named package directory are accepted."""
    urdf = tmp_path / "robot" / "arm.urdf"
    urdf.parent.mkdir()
    check_urdf(arm_urdf(mesh="meshes/a.stl"), urdf_path=urdf)
    check_urdf(arm_urdf(mesh=str(tmp_path / "extra" / "b.stl")), urdf, [tmp_path / "extra"])


def test_loader_refuses_before_pinocchio(tmp_path: Path):
    """load_exoskeleton refuses a bad file with the guard's URDFError."""
    path = tmp_path / "bad.urdf"
    path.write_text(arm_urdf(mass="-1"))
    with pytest.raises(URDFError, match="link 'link1': mass"):
        load_exoskeleton(path)


def test_toml_unknown_key_refused(tmp_path: Path):
    """A sidecar key that is not a DSOVSAParams field is refused, naming actuator and key."""
    path = tmp_path / "arm.urdf"
    path.write_text(arm_urdf(transmission_joint="joint1"))
    (tmp_path / "arm.actuators.toml").write_text("[a1]\nspring_constnt = 5.0\n")
    with pytest.raises(URDFError, match=r"actuator 'a1'.spring_constnt: is not a DSOVSAParams"):
        load_exoskeleton(path)


def test_toml_unknown_actuator_refused(tmp_path: Path):
    """A sidecar table naming an actuator no transmission declares is refused."""
    path = tmp_path / "arm.urdf"
    path.write_text(arm_urdf(transmission_joint="joint1"))
    (tmp_path / "arm.actuators.toml").write_text("[a2]\nnominal_torque = 5.0\n")
    with pytest.raises(URDFError, match=r"actuator 'a2': in arm.actuators.toml is not declared"):
        load_exoskeleton(path)


def test_toml_override_applied(tmp_path: Path):
    """A valid sidecar key overrides that DSOVSAParams field only."""
    path = tmp_path / "arm.urdf"
    path.write_text(arm_urdf(transmission_joint="joint1"))
    (tmp_path / "arm.actuators.toml").write_text("[a1]\nspring_constant = 50000.0\n")
    params = load_exoskeleton(path).actuator_params[0]
    assert params.spring_constant == 50000.0
    assert params.nominal_torque == 55.7


def test_toml_bad_value_refused(tmp_path: Path):
    """A sidecar value DSOVSAParams refuses is a URDFError naming actuator and field."""
    path = tmp_path / "arm.urdf"
    path.write_text(arm_urdf(transmission_joint="joint1"))
    (tmp_path / "arm.actuators.toml").write_text("[a1]\nspring_constant = -5.0\n")
    with pytest.raises(URDFError, match=r"actuator 'a1'.spring_constant: spring_constant = -5.0"):
        load_exoskeleton(path)


def test_floating_joint_refused():
    """A floating joint (mobile base) is refused: the loader takes fixed-base arms."""
    refused(arm_urdf(joint_type="floating"), r"joint 'joint1': type 'floating' is not supported")


LINK = '<link name="{name}">' + INERTIAL.format(mass=1, ixx=0.01, iyy=0.01, izz=0.001) + "</link>"


def chain_urdf(joints: int) -> str:
    """A serial chain of ``joints`` revolute joints (and ``joints + 1`` links)."""
    links = "".join(LINK.format(name=f"l{i}") for i in range(joints + 1))
    body = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        for i in range(joints)
    )
    return f'<robot name="chain">{links}{body}</robot>'


def test_joint_count_is_bounded():
    """64 joints pass; 65 are refused before any parser builds a model (Pinocchio's memory)."""
    assert len(check_urdf(chain_urdf(MAX_JOINTS)).joint_types) == MAX_JOINTS
    refused(chain_urdf(MAX_JOINTS + 1), f"65 <joint> elements, above the {MAX_JOINTS} bound")


def test_link_count_is_bounded():
    """More than MAX_JOINTS + 1 links are refused, even without joints."""
    links = "".join(LINK.format(name=f"l{i}") for i in range(MAX_JOINTS + 2))
    refused(f'<robot name="r">{links}</robot>', "66 <link> elements, above the 65 bound")


def test_geometry_count_is_bounded():
    """Thousands of visuals in one link are refused before Pinocchio builds geometry objects."""
    visual = '<visual><geometry><sphere radius="0.1"/></geometry></visual>'
    refused(f'<robot name="r"><link name="a">{visual * 600}</link></robot>', "above the 512")


def swap(old: str, new: str) -> str:
    """The template arm with one piece of text replaced."""
    text = arm_urdf()
    assert old in text
    return text.replace(old, new)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ('<robot name="empty"/>', "no <link>: an empty robot"),
        (
            swap('<child link="link1"/>', '<child link="ghost"/>'),
            "joint 'joint1': child link 'ghost'",
        ),
        (swap('<parent link="base"/>', '<parent link="nope"/>'), "parent link 'nope' is not"),
        (swap('<link name="base"/>', '<link name="base"/><link name="base"/>'), "'base'.*twice"),
        (swap('<link name="base"/>', '<link name="base"/><link name="island"/>'), "second root"),
        (swap('<parent link="base"/>', '<parent link="link1"/>'), "to itself"),
    ],
)
def test_structural_errors_are_refused_naming_the_element(text, match):
    """Empty robot, unknown/duplicate links, two roots, self-loops: URDFError naming it."""
    refused(text, match)


def test_cycle_and_two_parents_are_refused():
    """Joints that close a loop, or give a link two parents, are refused naming the link."""
    two_parents = chain_urdf(2).replace(
        "</robot>",
        '<joint name="extra" type="fixed"><parent link="l0"/><child link="l2"/></joint></robot>',
    )
    refused(two_parents, "link 'l2': is the child of two joints")
    loop = chain_urdf(2).replace(
        "</robot>",
        '<joint name="back" type="fixed"><parent link="l2"/><child link="l0"/></joint></robot>',
    )
    refused(loop, "cycle")
    detached = chain_urdf(2).replace(
        "</robot>",
        LINK.format(name="a")
        + LINK.format(name="b")
        + '<joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>'
        + '<joint name="ba" type="fixed"><parent link="b"/><child link="a"/></joint></robot>',
    )
    refused(detached, "child of two joints|cycle|not reachable")


def test_duplicate_joint_and_prismatic_without_limit_are_refused():
    """A joint name used twice, and a prismatic joint without <limit>, are refused."""
    twice = chain_urdf(2).replace('name="j1"', 'name="j0"')
    refused(twice, "joint 'j0': is declared twice")
    no_limit = arm_urdf(joint_type="prismatic")
    no_limit = no_limit.replace('<limit lower="-1" upper="1" effort="10" velocity="2"/>', "")
    refused(no_limit, "joint 'joint1': a prismatic joint needs a <limit>")


@pytest.mark.parametrize(
    ("shape", "match"),
    [
        ('<box size="0.1 0 0.1"/>', r"box size = \[0.1, 0.0, 0.1\] m must be > 0"),
        ('<box size="0.1 nan 0.1"/>', "box size .* finite"),
        ('<box size="0.1 0.1"/>', "box size .* 3 finite numbers"),
        ('<cylinder radius="0" length="0.2"/>', "cylinder radius = 0.0 m must be > 0"),
        ('<cylinder radius="0.05" length="inf"/>', "cylinder length = 'inf' must be finite"),
        ('<cylinder radius="0.05"/>', "cylinder length is missing"),
        ('<sphere radius="-0.1"/>', "sphere radius = -0.1 m must be > 0"),
        ('<mesh filename="/m.stl" scale="1 0 1"/>', "mesh scale = .* must be > 0"),
        ("<teapot/>", "<teapot> is not a shape"),
        ("", "has no <geometry> shape"),
    ],
)
def test_visual_geometry_must_be_finite_and_positive(shape, match):
    """Non-finite or non-positive box, cylinder, sphere and mesh-scale values are refused."""
    text = swap("</link>", f"<visual><geometry>{shape}</geometry></visual></link>")
    error = refused(text, match, package_dirs=["/"])
    assert error.element == "link 'link1' visual 0"


def test_collision_geometry_is_checked_too():
    """A zero-radius collision sphere is refused like a visual one."""
    text = swap(
        "</link>", '<collision><geometry><sphere radius="0"/></geometry></collision></link>'
    )
    assert refused(text, "sphere radius").element == "link 'link1' collision 0"


def test_non_utf8_bytes_are_a_urdf_error(tmp_path: Path):
    """Latin-1 bytes, or a declared non-UTF-8 encoding, are a URDFError naming the byte."""
    latin = arm_urdf().replace('name="arm"', 'name="bra\xe7o"').encode("latin-1")
    refused(latin, r"not UTF-8 text: byte \d+ \(0xe7\)")
    declared = b'<?xml version="1.0" encoding="ISO-8859-1"?>' + arm_urdf().encode()
    refused(declared, "declares a non-UTF-8 encoding")
    path = tmp_path / "arm.urdf"
    path.write_bytes(latin)
    with pytest.raises(URDFError, match="arm.urdf: not UTF-8"):
        load_exoskeleton(path)
