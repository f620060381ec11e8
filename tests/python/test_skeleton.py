"""Skeleton, joint angles, BVH and .mot export (docs/skeleton.md) on the real walking2 take."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import DATA
from ptmocap import _core
from ptmocap.cli import main
from ptmocap.io import read_take
from ptmocap.model_fit import fit_model, load_segments
from ptmocap.skeleton import (
    Skeleton,
    angle_names,
    default_sequence,
    part_poses,
    skeleton_from_markers,
)
from scipy.spatial.transform import Rotation

TAKE = DATA / "opensim-core_walking2.c3d"
SEGMENTS = DATA / "segments" / "opensim-core_walking2.yaml"


@pytest.fixture(scope="module")
def walking2():
    take = read_take(TAKE)
    pts = take.points.copy()
    pts[np.all(pts == 0.0, axis=2)] = np.nan
    model, _ = fit_model(load_segments(SEGMENTS), pts, take.labels)
    return model, pts, take


@pytest.fixture(scope="module")
def motion(walking2):
    model, pts, take = walking2
    return skeleton_from_markers(model, pts, take.labels, take.rate)


@pytest.fixture(scope="module")
def model_yaml(walking2, tmp_path_factory):
    path = tmp_path_factory.mktemp("skeleton") / "walking2.yaml"
    walking2[0].save(path)
    return path


class TestAngles:
    @pytest.mark.parametrize("seq", ["ZXY", "YXY", "XYZ", "ZYX", "XZX", "YZX"])
    def test_matches_scipy_intrinsic_sequence(self, seq):
        rng = np.random.default_rng(1)
        for _ in range(50):
            q = rng.uniform(-3.0, 3.0, 3)
            q[1] = rng.uniform(0.1, 3.0) if seq[0] == seq[2] else rng.uniform(-1.5, 1.5)
            r = Rotation.from_euler(seq, q).as_matrix()  # upper case: intrinsic
            got, gimbal = _core.decompose_angles(r, seq)
            assert not gimbal
            np.testing.assert_allclose(got, q, atol=1e-9)
            np.testing.assert_allclose(_core.compose_angles(q, seq), r, atol=1e-12)

    def test_continuous_across_180(self):
        prev = None
        out = []
        for a in np.radians(np.arange(150.0, 230.0, 5.0)):
            r = Rotation.from_euler("ZXY", [a, 0.1, -0.2]).as_matrix()
            prev, _ = _core.decompose_angles(r, "ZXY", prev)
            out.append(prev[0])
        assert np.all(np.diff(out) > 0) and np.degrees(out[-1]) == pytest.approx(225.0)

    def test_bad_sequence_is_an_error(self):
        with pytest.raises(ValueError, match="rotation sequence 'ZZX'"):
            _core.decompose_angles(np.eye(3), "ZZX")

    def test_names(self):
        assert default_sequence("rupperarm") == "YXY" and default_sequence("lthigh") == "ZXY"
        assert angle_names("pelvis", "ZXY", root=True) == [
            "pelvis_tilt",
            "pelvis_list",
            "pelvis_rotation",
        ]
        assert angle_names("lshank", "ZXY")[0] == "lshank_flexion"


class TestSkeleton:
    def test_tree_hinges_and_lengths(self, motion):
        sk = motion.skeleton
        assert sk.bone_names[0] == "pelvis"
        parents = {b.name: b.parent for b in sk.bones}
        assert (
            parents["lshank"] == "lthigh"
            and parents["lfoot"] == "lshank"
            and parents["head"] == "trunk"
        )
        assert sk.hinge_bones == ["lshank", "rshank"]
        lengths = {b.name: b.length_mm for b in sk.bones}
        # An adult's thigh and shank (hip-knee, knee-ankle joint centres), mm.
        for bone in ("lthigh", "rthigh", "lshank", "rshank"):
            assert 350 < lengths[bone] < 550, (bone, lengths[bone])

    def test_knee_flexes_through_gait(self, motion):
        k = motion.skeleton.bone_names.index("lshank")
        flex = motion.angles_deg[:, k, 0]
        flex = flex[np.isfinite(flex)]
        # Walking: the knee flexes some 60 degrees in swing and its angle never jumps (the largest
        # step, 7 degrees at frame 615, is a glitch of the take's own shank markers).
        assert 45 < np.ptp(flex) < 90
        assert np.abs(np.diff(flex)).max() < 10

    def test_missing_shank_gets_estimated_angles(self, walking2, motion):
        model, pts, take = walking2
        names = motion.skeleton.bone_names
        k = names.index("lshank")
        gap = np.arange(530, 590)  # 0.24 s of swing, every part found in the take
        assert motion.valid[gap].all() and not motion.estimated[gap].any()
        lost = pts.copy()
        lost[np.ix_(gap, [take.labels.index(m) for m in model.parts["lshank"].markers])] = np.nan
        est = skeleton_from_markers(model, lost, take.labels, take.rate)
        assert est.valid[gap, k].all() and est.estimated[gap, k].all()
        assert not est.estimated[gap][:, [names.index("lthigh"), names.index("lfoot")]].any()
        flexion_err = np.abs(est.angles_deg[gap, k, 0] - motion.angles_deg[gap, k, 0])
        assert flexion_err.max() < 5.0, flexion_err.max()

    def test_unlabeled_take_is_a_clear_error(self, walking2):
        model = walking2[0]
        with pytest.raises(Exception, match="not in the take"):
            part_poses(model, np.zeros((3, 2, 3)), ["A", "B"])

    def test_model_without_joints_is_a_config_error(self, walking2):
        from ptmocap.errors import ConfigError

        _, pts, take = walking2
        model, _ = fit_model(load_segments(SEGMENTS), pts, take.labels, joints=False)
        with pytest.raises(ConfigError, match="no link with a joint"):
            Skeleton.build(model)

    def test_unknown_root_is_a_config_error(self, walking2):
        with pytest.raises(Exception, match="no part 'nose'"):
            Skeleton.build(walking2[0], root="nose")


class TestExport:
    def test_bvh_round_trip_through_bvhio(self, motion, tmp_path):
        bvhio = pytest.importorskip("bvhio")
        from ptmocap.io.bvh import write_bvh

        path = tmp_path / "walking2.bvh"
        write_bvh(path, motion)
        root = bvhio.readAsHierarchy(str(path))
        sk = motion.skeleton
        lab = sk.world_from_lab
        joints = {j.Name: j for j, _, _ in root.layout()}
        assert set(sk.bone_names) <= set(joints)
        checked, worst = 0, 0.0
        for f in range(0, motion.num_frames, 7):
            root.loadPose(f)
            for k, name in enumerate(sk.bone_names):
                if not motion.valid[f, k]:
                    continue
                got = np.array(list(joints[name].PositionWorld))
                worst = max(worst, float(np.abs(got - lab.T @ motion.joints_mm[f, k]).max()))
                checked += 1
        assert checked > 500 and worst < 1.0, worst

    def test_bvh_structure_through_bvh_parser(self, motion, tmp_path):
        bvh = pytest.importorskip("bvh")
        from ptmocap.io.bvh import write_bvh

        path = tmp_path / "walking2.bvh"
        write_bvh(path, motion)
        mocap = bvh.Bvh(path.read_text())
        assert mocap.nframes == motion.num_frames
        assert mocap.frame_time == pytest.approx(1.0 / motion.rate_hz)
        assert set(mocap.get_joints_names()) == set(motion.skeleton.bone_names)
        assert mocap.joint_parent("lshank").name == "lthigh"
        # The knee in the thigh's segment frame: straight down its Y axis, the thigh's length.
        thigh = {b.name: b for b in motion.skeleton.bones}["lthigh"]
        np.testing.assert_allclose(
            mocap.joint_offset("lshank"), [0.0, -thigh.length_mm, 0.0], atol=1e-5
        )

    def test_mot_header_and_values(self, motion, tmp_path):
        from ptmocap.io.mot import motion_table, read_mot, write_mot

        path = tmp_path / "walking2.mot"
        t, names, values = motion_table(motion)
        write_mot(path, t, names, values)
        text = path.read_text().splitlines()
        assert text[:5] == [
            "Coordinates",
            "version=1",
            f"nRows={motion.num_frames}",
            f"nColumns={len(names) + 1}",
            "inDegrees=yes",
        ]
        header, cols, data = read_mot(path)
        assert cols == ["time", *names] and data.shape == (motion.num_frames, len(names) + 1)
        np.testing.assert_allclose(data[:, 1:], values, atol=1e-8, equal_nan=True)
        osim = pytest.importorskip("opensim")
        table = osim.TimeSeriesTable(str(path))
        assert table.getNumRows() == motion.num_frames
        assert list(table.getColumnLabels()) == names
        k = names.index("lshank_flexion")
        row = int(np.flatnonzero(np.isfinite(values[:, k]))[0])
        assert table.getDependentColumn("lshank_flexion")[row] == pytest.approx(
            values[row, k], abs=1e-7
        )

    def test_c3d_angles_as_vicon_writes_them(self, walking2, motion, tmp_path):
        import warnings

        import c3d
        from ptmocap.io import write_take
        from ptmocap.io.take import Take
        from ptmocap.skeleton import motion_take

        model, pts, take = walking2
        path = tmp_path / "walking2_angles.c3d"
        write_take(path, motion_take(motion, Take(pts, take.labels, take.rate)))
        back = read_take(path)
        names = motion.skeleton.bone_names
        b = names.index("lshank")
        want = np.where(motion.valid[:, [b]], motion.angles_deg[:, b], np.nan)
        np.testing.assert_allclose(
            back.points[:, back.labels.index("lshankAngles")], want, atol=1e-3, equal_nan=True
        )
        est = back.estimated()[:, back.labels.index("lshankJC")]
        assert est.any() and np.array_equal(est, motion.estimated[:, b])
        assert {"lshankAngles", "pelvisJC"} <= set(back.metadata["virtual"])
        with open(path, "rb") as f, warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "No analog data found in file."
            r = c3d.Reader(f)
            listed = [a.strip() for a in r.get("POINT:ANGLES").string_array]
            units = r.get("POINT:ANGLE_UNITS").string_array[0].strip()
        assert listed == [f"{n}Angles" for n in names] and units == "deg"


class TestCommand:
    def test_writes_bvh_and_mot(self, model_yaml, tmp_path, capsys):
        for out in ("w.bvh", "w.mot"):
            assert (
                main(["skeleton", str(TAKE), "--model", str(model_yaml), "-o", str(tmp_path / out)])
                == 0
            )
            assert (tmp_path / out).stat().st_size > 10000
        assert "hinges lshank, rshank" in capsys.readouterr().out

    @pytest.mark.parametrize(
        "extra, message",
        [
            (["-o", "{tmp}/w.csv"], "unknown output type '.csv'"),
            (["-o", "{tmp}/w.bvh", "--root", "nose"], "no part 'nose'"),
            (["-o", "{tmp}/w.bvh", "--hinge", "pelvis"], "no non-root bone 'pelvis'"),
            (["-o", "{tmp}/w.bvh", "--sequence", "lthigh=ZZX"], "rotation sequence 'ZZX'"),
        ],
    )
    def test_bad_input_is_one_line(self, model_yaml, tmp_path, capsys, extra, message):
        argv = ["skeleton", str(TAKE), "--model", str(model_yaml)] + [
            a.format(tmp=tmp_path) for a in extra
        ]
        assert main(argv) == 1
        err = capsys.readouterr().err
        assert message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_view_draws_the_bones(walking2, motion, model_yaml, tmp_path, capsys):
    from ptmocap.view import studio_frame
    from rerun.chunk import RrdReader

    out = tmp_path / "bones.rrd"
    assert (
        main(["view", str(TAKE), "--model", str(model_yaml), "--save", str(out), "--step", "50"])
        == 0
    )
    capsys.readouterr()
    strips = []
    for c in RrdReader(str(out)).stream().to_chunks():
        if c.entity_path != "/world/bones" or c.is_static:
            continue
        rb = c.to_record_batch()
        if "LineStrips3D:strips" in rb.schema.names:
            strips += list(
                zip(rb.column("frame").to_pylist(), rb.column("LineStrips3D:strips").to_pylist())
            )
    assert len(strips) > 10
    # A frame with every bone: its 8 parent-child segments and 3 leaf ends, at the skeleton's
    # joints (moved into the view's studio frame like the markers).
    take = walking2[2]
    shift = (studio_frame(take) - take.points)[np.isfinite(take.points)].reshape(-1, 3)[0]
    frame, segs = next((f, s) for f, s in strips if motion.valid[f - take.first_frame].all())
    f = frame - take.first_frame
    segs = np.array(segs, dtype=float)
    assert segs.shape == (len(motion.skeleton.bones) - 1 + 3, 2, 3)
    names = motion.skeleton.bone_names
    k = names.index("lshank")
    want = np.stack([motion.joints_mm[f, names.index("lthigh")], motion.joints_mm[f, k]]) + shift
    assert np.min([np.abs(s - want).max() for s in segs]) < 1e-3


def test_qtm_rt_receives_skeletons(walking2):
    """The QTM RT Skeleton component, read by qtm-rt: the segments' world poses (Skeleton:global)
    are the skeleton's; local ones (Skeleton) compose back to them; GetParameters Skeleton
    nests the segments under their parents."""
    import asyncio
    import xml.etree.ElementTree as ET

    qtm_rt = pytest.importorskip("qtm_rt")
    from ptmocap.io.bvh import bvh_order
    from ptmocap.stream import TakePublisher, make_server

    model, _, take = walking2
    server = make_server(command_port=0, discovery_port=-1)
    pub = TakePublisher(server, take, model=model)
    pub.start()
    try:

        async def main():
            conn = await qtm_rt.connect("127.0.0.1", port=server.command_port)
            xml = await conn.get_parameters(parameters=["skeleton"])
            got = {}
            # One stream each: qtm-rt keys a packet's components by type (both are type 18).
            for comp in ("skeleton:global", "skeleton"):
                got[comp] = []
                await conn.stream_frames(components=[comp], on_packet=got[comp].append)
                await asyncio.sleep(0.8)
                await conn.stream_frames_stop()
            conn.disconnect()
            return xml, got

        xml, packets = asyncio.run(asyncio.wait_for(main(), 15))
    finally:
        pub.stop()
        server.stop()
    root = ET.fromstring(xml)
    motion = pub.skeleton
    sk = motion.skeleton
    segs = root.findall(".//Skeleton/Segments//Segment")
    assert [s.get("Name") for s in segs] == [sk.bone_names[k] for k in bvh_order(sk)]
    shank = root.find(".//Segment[@Name='lthigh']/Segment[@Name='lshank']")
    assert shank is not None and shank.get("Parent_ID") == str(sk.bone_names.index("lthigh") + 1)
    checked = 0
    for comp, got in packets.items():
        assert len(got) > 50, comp
        for p in got:
            k = pub.published[p.framenumber]
            _, skeletons = p.get_skeletons()
            assert len(skeletons) == 1
            for b, (seg_id, pos, rot) in enumerate(skeletons[0]):
                assert seg_id == b + 1
                if not motion.valid[k, b]:
                    assert np.isnan(pos.x)
                    continue
                want = Rotation.from_matrix(motion.world_from_segment[k, b])
                r = Rotation.from_quat([rot.x, rot.y, rot.z, rot.w])
                xyz = np.array([pos.x, pos.y, pos.z])
                parent = sk.bones[b].parent
                if comp == "skeleton" and parent is not None:  # relative to the parent segment
                    q = sk.bone_names.index(parent)
                    pw = Rotation.from_matrix(motion.world_from_segment[k, q])
                    xyz = pw.apply(xyz) + motion.joints_mm[k, q]
                    r = pw * r
                np.testing.assert_allclose(xyz, motion.joints_mm[k, b], atol=0.05)
                assert (want.inv() * r).magnitude() < 1e-5
                checked += 1
    assert checked > 500
