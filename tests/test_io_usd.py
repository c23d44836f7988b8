"""quatanim.io.usd against usd-core, the oracle: stages authored here with pxr (never with quatanim) must
read as usd-core computes them, and every stage quatanim writes must compute, in usd-core, what
quatanim played.

World transforms on the usd-core side are ``UsdSkel.SkeletonQuery.ComputeJointWorldTransforms``
(joints) and ``UsdGeom.Xformable.ComputeLocalToWorldTransform`` (prims) at every time code; on
quatanim's, :func:`quatanim.skeleton.world_transforms` of the asset it read. Stages written by
quatanim are validated with usd-core's compliance rules (:func:`compliance_errors`).
"""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pxr = pytest.importorskip("pxr", reason="usd-core is not installed (pip install 'quatanim[usd]')")
from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, UsdUtils, Vt  # noqa: E402

import quatanim  # noqa: E402
from quatanim.skeleton import skeleton_of, world_transforms  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "samples"))
import make_usd_sample  # noqa: E402  (pxr only: the shot of the manual)

#: Agreement with usd-core's world matrices (entries; the stages here are about unit size).
WORLD_TOLERANCE = 1e-5


# -- usd-core's side --------------------------------------------------------------------------------


def compliance_errors(path) -> list[str]:
    """usd-core's compliance errors for the stage at ``path`` (``arkit=True`` rules for ``.usdz``).

    ``UsdUtils.ComplianceChecker`` where usd-core still has it; usd-core 25.x and later replaced it by
    the ``UsdValidation`` framework (its rules ported to C++), whose every registered validator runs.
    """
    try:
        from pxr.UsdUtils.complianceChecker import ComplianceChecker
    except ImportError:
        from pxr import UsdValidation

        validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
        stage = Usd.Stage.Open(str(path))
        errors = UsdValidation.ValidationContext(validators).Validate(stage)
        return [str(e.GetMessage()) for e in errors if e.GetType() == UsdValidation.ValidationErrorType.Error]
    checker = ComplianceChecker(arkit=str(path).endswith(".usdz"), skipARKitRootLayerCheck=False)
    checker.CheckCompliance(str(path))
    return list(checker.GetErrors()) + list(checker.GetFailedChecks())


def usd_world(path, codes) -> dict:
    """``{name: (T, 4, 4)}``: world matrices (column vectors) of every joint and Xformable prim, by usd-core."""
    stage = Usd.Stage.Open(str(path))
    cache = UsdSkel.Cache()
    for prim in stage.Traverse():
        if prim.IsA(UsdSkel.Root):
            cache.Populate(UsdSkel.Root(prim), Usd.PrimDefaultPredicate)
    result: dict = {}
    for k, code in enumerate(codes):
        time = Usd.TimeCode(float(code))
        for prim in stage.Traverse():
            if prim.IsA(UsdGeom.Xformable):
                matrix = np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(time)).T
                result.setdefault(str(prim.GetPath()), np.zeros((len(codes), 4, 4)))[k] = matrix
            if prim.IsA(UsdSkel.Skeleton):
                query = cache.GetSkelQuery(UsdSkel.Skeleton(prim))
                joints = query.ComputeJointWorldTransforms(UsdGeom.XformCache(time))
                for token, matrix in zip(query.GetJointOrder(), joints):
                    name = f"{prim.GetPath()}/{token}"
                    result.setdefault(name, np.zeros((len(codes), 4, 4)))[k] = np.array(matrix).T
    return result


def quatanim_world(asset, times) -> dict:
    """``{prim path: (T, 4, 4)}`` of quatanim's world transforms of the asset it read."""
    skeleton = skeleton_of(asset)
    world = world_transforms(skeleton, asset.clips[0], times)
    matrices = np.zeros(world.linear.shape[:2] + (4, 4))
    matrices[..., :3, :3], matrices[..., :3, 3], matrices[..., 3, 3] = world.linear, world.origin, 1.0
    return {prim: matrices[:, i] for i, prim in enumerate(asset.source.prims)}


def assert_reads_as_usd_core(path, codes=None, tolerance=WORLD_TOLERANCE) -> None:
    """quatanim's world matrices of the stage equal usd-core's at every time code (or ``codes``)."""
    stage = Usd.Stage.Open(str(path))
    rate = stage.GetTimeCodesPerSecond()
    if codes is None:
        codes = np.arange(math.floor(stage.GetStartTimeCode()), math.ceil(stage.GetEndTimeCode()) + 1)
    expected = usd_world(path, codes)
    got = quatanim_world(quatanim.load(str(path)), np.asarray(codes, dtype=float) / rate)
    shared = set(expected) & set(got)
    assert shared, "no prim in common"
    for name in sorted(shared):
        worst = np.abs(got[name] - expected[name]).max()
        assert worst <= tolerance, f"{name}: {worst:.3g} from usd-core"


# -- stages authored with pxr -----------------------------------------------------------------------


def rotation(axis, degrees) -> Gf.Quatf:
    return Gf.Quatf(Gf.Rotation(Gf.Vec3d(*axis), float(degrees)).GetQuat())


def reordered_skeleton(path, start=None, end=None):
    """A SkelRoot whose animation lists joints in another order, leaves ``arm/hand`` undriven, and has
    sparse samples: rotations at 0, 5, 17 and 30, translations at 0 and 30, scales one default."""
    stage = Usd.Stage.CreateNew(str(path))
    stage.SetTimeCodesPerSecond(30)
    if start is not None:
        stage.SetStartTimeCode(start)
        stage.SetEndTimeCode(end)
    root = UsdSkel.Root.Define(stage, "/Rig")
    UsdGeom.Xformable(root).AddTranslateOp().Set(Gf.Vec3d(0.5, 0, 0))
    skeleton = UsdSkel.Skeleton.Define(stage, "/Rig/Skel")
    tokens = ["hip", "hip/spine", "hip/spine/arm", "hip/spine/arm/hand", "hip/leg"]
    skeleton.CreateJointsAttr(tokens)
    rest = [Gf.Matrix4d(1).SetTranslate(Gf.Vec3d(0, 0.3, 0.05 * k)) for k in range(len(tokens))]
    rest[3] = Gf.Matrix4d(1).SetRotate(rotation((0, 0, 1), 30)).SetTranslateOnly(Gf.Vec3d(0.2, 0.1, 0))
    skeleton.CreateRestTransformsAttr(Vt.Matrix4dArray(rest))
    skeleton.CreateBindTransformsAttr(Vt.Matrix4dArray(rest))
    animation = UsdSkel.Animation.Define(stage, "/Rig/Skel/Anim")
    driven = ["hip/leg", "hip/spine/arm", "hip", "hip/spine"]
    animation.CreateJointsAttr(driven)
    rotations = animation.CreateRotationsAttr()
    for code in (0, 5, 17, 30):
        rotations.Set(Vt.QuatfArray([rotation((1, 0, 0), 3 * code), rotation((0, 1, 1), 5 * code),
                                     rotation((0, 1, 0), -2 * code), rotation((1, 1, 0), code)]), code)
    translations = animation.CreateTranslationsAttr()
    translations.Set(Vt.Vec3fArray([(0, -0.4, 0), (0.3, 0, 0), (0, 1, 0), (0, 0.3, 0)]), 0)
    translations.Set(Vt.Vec3fArray([(0, -0.4, 0), (0.3, 0, 0), (0.2, 1, 0.5), (0, 0.3, 0)]), 30)
    animation.CreateScalesAttr().Set(Vt.Vec3hArray([(1, 1, 1)] * 4))
    UsdSkel.BindingAPI.Apply(skeleton.GetPrim()).CreateAnimationSourceRel().SetTargets([animation.GetPath()])
    stage.GetRootLayer().Save()
    return path


def xform_stack(path):
    """An Xform with rotateXYZ (all three angles moving), a half-precision orient and a scale, below a
    translated parent, a static child, and a prim with !resetXformStack! and a transform matrix."""
    stage = Usd.Stage.CreateNew(str(path))
    stage.SetTimeCodesPerSecond(24)
    parent = UsdGeom.Xform.Define(stage, "/World")
    parent.AddTranslateOp().Set(Gf.Vec3d(1, 2, 3))
    arm = UsdGeom.Xform.Define(stage, "/World/Arm")
    euler, orient, scale = arm.AddRotateXYZOp(), arm.AddOrientOp(UsdGeom.XformOp.PrecisionHalf), arm.AddScaleOp()
    for code in (0, 10, 24):
        euler.Set(Gf.Vec3f(3 * code, 2 * code, -code), code)
        orient.Set(Gf.Quath(Gf.Quatd(Gf.Rotation(Gf.Vec3d(0, 0, 1), 4 * code).GetQuat())), code)
    scale.Set(Gf.Vec3f(1, 2, 3), 0)
    scale.Set(Gf.Vec3f(2, 2, 2), 24)
    UsdGeom.Xform.Define(stage, "/World/Arm/Hand").AddTranslateOp().Set(Gf.Vec3d(0, 0, 1))
    free = UsdGeom.Xform.Define(stage, "/World/Free")
    free.SetResetXformStack(True)
    matrix = free.AddTransformOp()
    matrix.Set(Gf.Matrix4d(1).SetTranslate(Gf.Vec3d(0, 1, 0)), 0)
    matrix.Set(Gf.Matrix4d(1).SetRotate(Gf.Rotation(Gf.Vec3d(0, 1, 0), 60)).SetTranslateOnly(Gf.Vec3d(2, 1, 0)),
               12)
    stage.GetRootLayer().Save()
    return path


def z_up_centimetres(path):
    """A +Z up, centimetre stage: a 1 m tall joint chain on a 2 m wide turntable."""
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    stage.SetStartTimeCode(0)
    stage.SetEndTimeCode(24)
    table = UsdGeom.Xform.Define(stage, "/Table")
    table.AddTranslateOp().Set(Gf.Vec3d(200, 0, 0))
    spin = table.AddRotateZOp()
    spin.Set(0.0, 0)
    spin.Set(90.0, 24)
    UsdGeom.Xform.Define(stage, "/Table/Top").AddTranslateOp().Set(Gf.Vec3d(0, 100, 100))
    stage.GetRootLayer().Save()
    return path


# -- reading ----------------------------------------------------------------------------------------


def test_skeleton_with_reordered_animation_and_undriven_joint_reads_as_usd_core(tmp_path):
    path = reordered_skeleton(tmp_path / "rig.usda")
    assert_reads_as_usd_core(path)
    asset = quatanim.load(str(path))
    animated = {t.target for t in asset.clips[0].tracks}
    assert "hand" not in animated and {"hip", "spine", "arm", "leg"} <= animated
    keys = {(t.target, t.path): t.times.size for t in asset.clips[0].tracks}
    assert keys["hip", "rotation"] == 4  # sparse keys kept sparse: usd-core slerps as quatanim plays
    # between time codes too
    assert_reads_as_usd_core(path, codes=np.linspace(0, 30, 97))


def test_start_and_end_time_codes_bound_the_clip(tmp_path):
    path = reordered_skeleton(tmp_path / "rig.usda", start=3, end=20)
    asset = quatanim.load(str(path))
    assert asset.clips[0].time_range == (3 / 30, 20 / 30)
    assert_reads_as_usd_core(path, codes=np.arange(3, 21))


def test_xform_op_stack_reads_as_usd_core(tmp_path):
    path = xform_stack(tmp_path / "stack.usda")
    assert_reads_as_usd_core(path, codes=np.arange(0, 25))
    asset = quatanim.load(str(path))
    arm = [t for t in asset.clips[0].tracks if t.target == "Arm" and t.path == "rotation"][0]
    assert arm.times.size == 25  # two Euler angles move: a key at every time code
    assert skeleton_of(asset).parents[asset.source.prims.index("/World/Free")] == -1  # !resetXformStack!


def test_usdz_reads_as_usd_core(tmp_path):
    layer = reordered_skeleton(tmp_path / "rig.usdc")
    package = tmp_path / "rig.usdz"
    assert UsdUtils.CreateNewUsdzPackage(Sdf.AssetPath(str(layer)), str(package))
    assert_reads_as_usd_core(package, codes=np.arange(0, 31))


def test_z_up_centimetres_stage_reads_in_its_units_and_a_gltf_shows_it_in_metres_y_up(tmp_path, run_cli):
    path = z_up_centimetres(tmp_path / "table.usda")
    assert_reads_as_usd_core(path)
    result = run_cli(["inspect", path])
    assert result.status == 0
    assert "meters per unit: 0.01, up axis: Z" in result.stdout.decode()
    out = tmp_path / "table.glb"
    assert run_cli(["resample", path, "--fps", "24", "-o", out]).status == 0
    from world_player import load_player

    player = load_player(str(out))
    world = player.world(np.arange(0, 25) / 24.0, 0)
    expected = usd_world(path, np.arange(0, 25))["/Table/Top"]
    z_to_y = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], dtype=float)  # glTF (x, y, z) = (x, z, -y)
    top = world[:, player.node_names.index("Top")]
    assert np.abs(top[:, :3, 3] - 0.01 * expected[:, :3, 3] @ z_to_y.T).max() < 1e-6


# -- bad inputs -------------------------------------------------------------------------------------


def _bad_stages(folder: Path) -> dict:
    folder.mkdir()
    cases = {}
    good = Usd.Stage.CreateNew(str(folder / "full.usdc"))
    op = UsdGeom.Xform.Define(good, "/A").AddTranslateOp()
    for code in range(50):
        op.Set(Gf.Vec3d(code, 0, 0), code)
    good.GetRootLayer().Save()
    (folder / "truncated.usdc").write_bytes((folder / "full.usdc").read_bytes()[:400])
    cases["truncated"] = (folder / "truncated.usdc", "truncated")
    (folder / "syntax.usda").write_text('#usda 1.0\ndef Xform "A" {\n  double3 xformOp:translate.timeSamples = { 0: (1')
    cases["syntax"] = (folder / "syntax.usda", "cannot open")
    (folder / "text.usd").write_text("hello, world\n")
    cases["not usd"] = (folder / "text.usd", "cannot open")
    still = Usd.Stage.CreateNew(str(folder / "still.usda"))
    UsdGeom.Xform.Define(still, "/Still").AddTranslateOp().Set(Gf.Vec3d(1, 0, 0))
    still.GetRootLayer().Save()
    cases["no animation"] = (folder / "still.usda", "no animation")
    orphan = Usd.Stage.CreateNew(str(folder / "orphan.usda"))
    animation = UsdSkel.Animation.Define(orphan, "/Loose/Anim")
    animation.CreateJointsAttr(["a"])
    animation.CreateRotationsAttr().Set(Vt.QuatfArray([Gf.Quatf(1)]), 0)
    orphan.GetRootLayer().Save()
    cases["orphan"] = (folder / "orphan.usda", "/Loose/Anim")
    flat = Usd.Stage.CreateNew(str(folder / "flat.usda"))
    scale = UsdGeom.Xform.Define(flat, "/Flat").AddScaleOp()
    scale.Set(Gf.Vec3f(1, 1, 1), 0)
    scale.Set(Gf.Vec3f(1, 0, 1), 10)
    flat.GetRootLayer().Save()
    cases["zero scale"] = (folder / "flat.usda", "/Flat")
    shear = Usd.Stage.CreateNew(str(folder / "shear.usda"))
    xform = UsdGeom.Xform.Define(shear, "/Shear")
    xform.AddRotateZOp().Set(45.0)
    squash = xform.AddScaleOp()
    squash.Set(Gf.Vec3f(1, 1, 1), 0)
    squash.Set(Gf.Vec3f(2, 1, 1), 10)
    xform.AddRotateZOp(opSuffix="after").Set(30.0)
    shear.GetRootLayer().Save()
    cases["shear"] = (folder / "shear.usda", "shear")
    return cases


@pytest.mark.parametrize("command", [["inspect"], ["resample", "--fps", "24", "-o", "OUT.glb"],
                                     ["compress", "--error", "0.001", "-o", "OUT.glb"]])
def test_bad_stages_are_one_error_line_and_nothing_written(tmp_path, run_cli, command):
    for name, (path, expected) in _bad_stages(tmp_path / "stages").items():
        output = tmp_path / f"{name}.glb"
        argv = [command[0], path] + [str(output) if a == "OUT.glb" else a for a in command[1:]]
        result = run_cli(argv)
        assert result.status == 1, (name, result.stderr)
        assert len(result.stderr_lines) == 1 and result.stderr_lines[0].startswith("Error: "), (name, result.stderr)
        assert str(path) in result.stderr and expected in result.stderr, (name, result.stderr)
        assert not output.exists(), name


def test_without_usd_core_a_usd_input_or_output_names_the_extra(tmp_path):
    blocker = ("import sys\nclass Block:\n    def find_spec(self, name, path=None, target=None):\n"
               "        if name == 'pxr' or name.startswith('pxr.'):\n            raise ImportError(name)\n"
               "sys.meta_path.insert(0, Block())\nfrom quatanim.cli import main\nmain(sys.argv[1:])\n")
    shutil.copy(ROOT / "samples" / "shot.usda", tmp_path / "shot.usda")
    for argv in (["inspect", "shot.usda"], ["resample", str(ROOT / "samples" / "rig.glb"), "--fps", "30", "-o",
                                            "rig.usda"]):
        done = subprocess.run([sys.executable, "-c", blocker, *argv], cwd=tmp_path, capture_output=True, text=True,
                              timeout=120)
        assert done.returncode == 1, done.stderr
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and "pip install 'quatanim[usd]'" in lines[0], done.stderr
    assert not (tmp_path / "rig.usda").exists()


# -- writing ----------------------------------------------------------------------------------------


def _stage_world(path, times) -> dict:
    """usd-core's world matrices of a stage quatanim wrote, by node name (jointNames, or prim name)."""
    stage = Usd.Stage.Open(str(path))
    rate = stage.GetTimeCodesPerSecond()
    codes = np.asarray(times) * rate
    world = usd_world(path, codes)
    names = {}
    for prim in stage.Traverse():
        if prim.IsA(UsdSkel.Skeleton):
            skeleton = UsdSkel.Skeleton(prim)
            for token, name in zip(skeleton.GetJointsAttr().Get(), skeleton.GetJointNamesAttr().Get()):
                names[str(name)] = world[f"{prim.GetPath()}/{token}"]
        elif prim.IsA(UsdGeom.Xform) and prim.GetPath() != Sdf.Path("/Root"):
            names[prim.GetDisplayName() or prim.GetName()] = world[str(prim.GetPath())]
    return names


def test_gltf_to_usd_to_gltf_keeps_every_world_transform(tmp_path, run_cli):
    from world_player import load_player

    source = ROOT / "samples" / "rig.glb"
    stage, back = tmp_path / "rig.usda", tmp_path / "rig.glb"
    result = run_cli(["resample", source, "--fps", "30", "--animation", "walk", "-o", stage])
    assert result.status == 0, result.stderr
    assert compliance_errors(stage) == []
    assert run_cli(["resample", stage, "--fps", "30", "-o", back]).status == 0
    original, played = load_player(str(source)), load_player(str(back))
    walk = original.animation_names.index("walk")
    times = np.arange(0, 31) / 30.0
    before, after = original.world(times, walk), played.world(times, 0)
    size = np.abs(before[:, :, :3, 3]).max()
    usd = _stage_world(stage, times)
    # UsdSkel stores scales as half3: a scale track (the rig's chest breathes) is kept to half's precision,
    # 2^-11 of the scale, for its node and the nodes below it; everything else within 1e-6 of the size.
    scaled = {original.node_names[c.node] for c in original.animations[walk] if c.path == "scale"}
    below = set()
    for i, name in enumerate(original.node_names):
        k = i
        while k >= 0:
            if original.node_names[k] in scaled:
                below.add(name)
            k = original.parents[k]
    assert below == {"chest", "neck", "arm_l", "arm_r"}
    for i, name in enumerate(original.node_names):
        j = played.node_names.index(name)
        tolerance = (2.0 ** -11 if name in below else 1e-6) * size
        assert np.abs(after[:, j] - before[:, i]).max() <= tolerance, name
        assert np.abs(usd[name] - before[:, i]).max() <= tolerance, name


def test_bvh_to_usd_matches_the_bvh_forward_kinematics(tmp_path, run_cli):
    from world_player import load_player

    source = ROOT / "samples" / "walk.bvh"
    stage = tmp_path / "walk.usda"
    assert run_cli(["resample", source, "--fps", "30", "-o", stage]).status == 2  # --units is required
    assert not stage.exists()
    result = run_cli(["resample", source, "--fps", "30", "-o", stage, "--units", "cm"])
    assert result.status == 0, result.stderr
    assert compliance_errors(stage) == []
    opened = Usd.Stage.Open(str(stage))
    assert UsdGeom.GetStageMetersPerUnit(opened) == 0.01 and opened.GetTimeCodesPerSecond() == 30
    assert UsdGeom.GetStageUpAxis(opened) == UsdGeom.Tokens.y
    bvh = load_player(str(source))
    times = np.arange(0, int(opened.GetEndTimeCode()) + 1) / 30.0
    expected = bvh.world(times, 0)
    usd = _stage_world(stage, times)
    size = np.abs(expected[:, :, :3, 3]).max()
    for i, name in enumerate(bvh.node_names):
        if name in usd:
            assert np.abs(usd[name] - expected[:, i]).max() <= 1e-5 * size, name


@pytest.mark.parametrize("suffix", [".usda", ".usdc", ".usd", ".usdz"])
def test_every_written_stage_is_compliant_and_plays_the_frames(tmp_path, run_cli, suffix):
    out = tmp_path / f"shot{suffix}"
    result = run_cli(["resample", ROOT / "samples" / "shot.usda", "--fps", "12", "-o", out])
    assert result.status == 0, result.stderr
    assert compliance_errors(out) == []
    stage = Usd.Stage.Open(str(out))
    assert stage.GetTimeCodesPerSecond() == 12 and (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0, 24)
    assert UsdGeom.GetStageMetersPerUnit(stage) == 0.01 and UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    times = np.arange(0, 25) / 12.0
    source = quatanim.load(str(ROOT / "samples" / "shot.usda"))
    expected = world_transforms(skeleton_of(source), source.clips[0], times)
    written = _stage_world(out, times)
    for i, name in enumerate(skeleton_of(source).names):
        if name in written:
            assert np.abs(written[name][:, :3, 3] - expected.origin[:, i]).max() < 1e-3, name  # cm: float32


def test_csv_without_hierarchy_writes_an_xform_stage(tmp_path, run_cli):
    out = tmp_path / "top.usda"
    assert run_cli(["resample", ROOT / "samples" / "spinning_top.csv", "--fps", "30", "-o", out]).status == 0
    assert compliance_errors(out) == []
    stage = Usd.Stage.Open(str(out))
    assert not any(prim.IsA(UsdSkel.Skeleton) for prim in stage.Traverse())
    asset = quatanim.load(str(ROOT / "samples" / "spinning_top.csv"))
    track = asset.clips[0].tracks[0]
    times = np.arange(0, 61) / 30.0
    from quatanim.convert import to_matrix
    from quatanim.resample import resample_clip

    frames = resample_clip(asset.clips[0], 30).tracks[0]
    expected = to_matrix(quatanim.resample.play_tracks([frames], times)[0])
    got = _stage_world(out, times)[track.target]
    assert np.abs(got[:, :3, :3] - expected).max() < 1e-6


# -- the "done when" ------------------------------------------------------------------------


def test_done_when_commands(tmp_path, run_cli):
    from world_player import load_player

    shot = tmp_path / "shot.usda"
    make_usd_sample.build(str(shot))
    codes = np.arange(0, 49)
    expected = usd_world(shot, codes)
    z_to_y = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], dtype=float)

    def metres(name):  # usd-core's position of a joint or prim, in glTF's metres, +Y up
        return 0.01 * expected[name][:, :3, 3] @ z_to_y.T

    # resample shot.usda --fps 24 -o shot.glb
    glb = tmp_path / "shot.glb"
    assert run_cli(["resample", shot, "--fps", "24", "-o", glb]).status == 0
    player = load_player(str(glb))
    world = player.world(codes / 24.0, 0)
    for name, prim in (("head", "/Shot/Character/Skeleton/hips/spine/head"), ("leg_r",
                       "/Shot/Character/Skeleton/hips/leg_r"), ("Turntable", "/Shot/Turntable")):
        assert np.abs(world[:, player.node_names.index(name), :3, 3] - metres(prim)).max() < 1e-6, name

    # compress shot.usdz -o small.glb --error 0.0001
    usdz = tmp_path / "shot.usdz"
    assert UsdUtils.CreateNewARKitUsdzPackage(Sdf.AssetPath(str(shot)), str(usdz))
    small = tmp_path / "small.glb"
    result = run_cli(["compress", usdz, "-o", small, "--error", "0.0001"])
    assert result.status == 0, result.stderr
    player = load_player(str(small))
    world = player.world(codes / 24.0, 0)
    for name, prim in (("head", "/Shot/Character/Skeleton/hips/spine/head"), ("Turntable", "/Shot/Turntable")):
        assert np.abs(world[:, player.node_names.index(name), :3, 3] - metres(prim)).max() <= 1e-4, name

    # resample walk.bvh --fps 30 -o walk.usda --units cm: test_bvh_to_usd_matches_the_bvh_forward_kinematics

    # inspect shot.usdc
    usdc = tmp_path / "shot.usdc"
    opened = Usd.Stage.Open(str(shot))  # kept: the layer lives as long as its stage
    assert opened.GetRootLayer().Export(str(usdc))
    result = run_cli(["inspect", usdc])
    assert result.status == 0, result.stderr
    text = result.stdout.decode()
    assert "time codes per second: 24" in text and "meters per unit: 0.01, up axis: Z" in text
    assert "gltf root: scale 0.01, Z up to Y up" in text
    result = run_cli(["inspect", usdc, "--json"])
    import json

    info = json.loads(result.stdout)["animations"][0]["info"]
    assert info["meters_per_unit"] == 0.01 and info["up_axis"] == "Z" and info["end_time_code"] == 48


def test_help_and_a_gltf_run_import_no_pxr(tmp_path):
    for argv in (["--help"], ["resample", str(ROOT / "samples" / "rig.glb"), "--fps", "30", "-o",
                              str(tmp_path / "x.glb")]):
        done = subprocess.run([sys.executable, "-X", "importtime", "-m", "quatanim", *argv], capture_output=True,
                              text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        imported = {line.split("|")[-1].strip().split(".")[0] for line in done.stderr.splitlines()
                    if line.startswith("import time:")}
        assert "quatanim" in imported and "pxr" not in imported


# -- every command, names, formats ------------------------------------------------------------------


def test_every_command_that_reads_animation_reads_a_stage(tmp_path, run_cli):
    shot = ROOT / "samples" / "shot.usda"
    glb = tmp_path / "shot.glb"
    assert run_cli(["resample", shot, "--fps", "24", "-o", glb]).status == 0
    assert run_cli(["check", shot]).status == 0
    result = run_cli(["diff", shot, glb, "--tolerance", "0.001deg"])  # the glTF plays the stage's channels
    assert result.status == 0, result.stdout
    result = run_cli(["convert", "quat-to-euler", shot, "--order", "ZYX", "-o", tmp_path / "angles.csv"])
    assert result.status == 0, result.stderr
    assert (tmp_path / "angles.csv").read_text().startswith("node,time,angle1,angle2,angle3\nTurntable,0.0,")
    pytest.importorskip("matplotlib")
    assert run_cli(["plot", shot, "--node", "head", "-o", tmp_path / "head.png"]).status == 0


def test_reduce_writes_a_stage_that_plays_within_the_tolerance(tmp_path, run_cli):
    source = reordered_skeleton(tmp_path / "rig.usda")
    out = tmp_path / "small.usda"
    result = run_cli(["reduce", source, "--tolerance", "0.05deg", "-o", out])
    assert result.status == 0, result.stderr
    assert compliance_errors(out) == []
    codes = np.arange(0, 31)
    before, after = usd_world(source, codes), usd_world(out, codes)
    stage = Usd.Stage.Open(str(out))
    skeleton = UsdSkel.Skeleton(stage.GetPrimAtPath("/Root/Skeleton"))
    tokens = dict(zip(skeleton.GetJointNamesAttr().Get(), skeleton.GetJointsAttr().Get()))
    for name in ("hip", "spine", "arm", "hand", "leg"):
        prim = next(key for key in before if key.endswith("/" + name))
        written = after[f"/Root/Skeleton/{tokens[name]}"]
        chain = 4 * 2 * 1.0 * math.sin(math.radians(0.05) / 2)  # four joints above, each within 0.05°, levers < 1
        assert np.abs(written[:, :3, 3] - before[prim][:, :3, 3]).max() <= chain + 1e-6, name
    assert_reads_as_usd_core(out)


def test_usage_errors_of_a_usd_output(tmp_path, run_cli):
    shot = ROOT / "samples" / "shot.usda"
    for argv in (["reduce", shot, "--tolerance", "0.1deg", "--method", "squad", "-o", tmp_path / "x.usda"],
                 ["resample", shot, "--fps", "24", "--matrices", "-o", tmp_path / "x.usdc"],
                 ["resample", shot, "--fps", "24", "--compress", "meshopt", "-o", tmp_path / "x.usdz"]):
        result = run_cli(argv)
        assert result.status == 2, (argv, result.stderr)
        assert len(result.stderr_lines) == 1 and result.stderr_lines[0].startswith("Error: ")
    assert not list(tmp_path.iterdir())


def test_input_format_usd_reads_a_stage_of_any_suffix(tmp_path, run_cli):
    for suffix, name in ((".usda", "shot.txt"), (".usdc", "shot.bin")):
        layer = tmp_path / f"shot{suffix}"
        opened = Usd.Stage.Open(str(ROOT / "samples" / "shot.usda"))
        assert opened.GetRootLayer().Export(str(layer))
        (tmp_path / name).write_bytes(layer.read_bytes())
        assert_reads_as_usd_core(layer)
        result = run_cli(["inspect", tmp_path / name, "--input-format", "usd", "--json"])
        assert result.status == 0, result.stderr
    result = run_cli(["inspect", ROOT / "samples" / "rig.csv", "--input-format", "usd"])
    assert result.status == 1 and "does not start as a USD file does" in result.stderr


def test_clashing_names_are_full_paths(tmp_path):
    path = tmp_path / "two.usda"
    stage = Usd.Stage.CreateNew(str(path))
    for side in ("Left", "Right"):
        UsdGeom.Xform.Define(stage, f"/{side}")
        spin = UsdGeom.Xform.Define(stage, f"/{side}/Arm").AddRotateYOp()
        spin.Set(0.0, 0)
        spin.Set(40.0, 10)
    stage.GetRootLayer().Save()
    asset = quatanim.load(str(path))
    assert sorted({t.target for t in asset.clips[0].tracks}) == ["/Left/Arm", "/Right/Arm"]
    assert "Left" in skeleton_of(asset).names
    assert_reads_as_usd_core(path, codes=np.arange(0, 11))


ROTATE_OPS = ("RotateX", "RotateY", "RotateZ", "RotateXYZ", "RotateXZY", "RotateYXZ", "RotateYZX", "RotateZXY",
              "RotateZYX")


@pytest.mark.parametrize("seed", range(4))
def test_random_op_stacks_and_skeletons_read_as_usd_core(tmp_path, seed):
    """Seeded stages: every rotate order, orients of each precision, a translate before or after the
    rotations, a uniform scale, random sparse sample times; a skeleton with a shuffled animation."""
    rng = np.random.default_rng(seed)
    path = tmp_path / "random.usda"
    stage = Usd.Stage.CreateNew(str(path))
    stage.SetTimeCodesPerSecond(float(rng.choice([24, 25, 30])))
    parent = "/"
    for depth in range(3):
        xform = UsdGeom.Xform.Define(stage, f"{parent.rstrip('/')}/Node{depth}")
        parent = str(xform.GetPath())
        names = list(rng.choice(ROTATE_OPS, size=2, replace=False))
        ops = [getattr(xform, f"Add{name}Op")() for name in names]
        precision = [UsdGeom.XformOp.PrecisionHalf, UsdGeom.XformOp.PrecisionFloat,
                     UsdGeom.XformOp.PrecisionDouble][depth]
        orient = xform.AddOrientOp(precision)
        scale = xform.AddScaleOp()
        translate = xform.AddTranslateOp(opSuffix="last") if depth == 1 else None
        codes = np.unique(rng.integers(0, 40, size=4))
        quat_type = {UsdGeom.XformOp.PrecisionHalf: Gf.Quath, UsdGeom.XformOp.PrecisionFloat: Gf.Quatf,
                     UsdGeom.XformOp.PrecisionDouble: Gf.Quatd}[precision]
        for code in codes:
            for name, op in zip(names, ops):
                values = rng.uniform(-90, 90, size=3 if len(name) > len("RotateX") else 1)  # three-axis ops
                op.Set(Gf.Vec3f(*values) if values.size == 3 else float(values[0]), float(code))
            q = Gf.Rotation(Gf.Vec3d(*rng.normal(size=3)), float(rng.uniform(-60, 60))).GetQuat()
            orient.Set(quat_type(q.GetReal(), *q.GetImaginary()), float(code))
            scale.Set(Gf.Vec3f(*([float(rng.uniform(0.5, 2))] * 3)), float(code))
            if translate is not None:
                translate.Set(Gf.Vec3d(*rng.normal(size=3)), float(code))
    UsdSkel.Root.Define(stage, "/Rig")
    skeleton = UsdSkel.Skeleton.Define(stage, "/Rig/Skel")
    tokens = ["a", "a/b", "a/b/c", "a/d", "a/d/e"]
    skeleton.CreateJointsAttr(tokens)
    skeleton.CreateRestTransformsAttr(Vt.Matrix4dArray(
        [Gf.Matrix4d(1).SetTranslate(Gf.Vec3d(*rng.normal(size=3))) for _ in tokens]))
    animation = UsdSkel.Animation.Define(stage, "/Rig/Skel/Anim")
    driven = [tokens[k] for k in rng.permutation(len(tokens))[:4]]
    animation.CreateJointsAttr(driven)
    for code in np.unique(rng.integers(0, 40, size=5)):
        animation.CreateRotationsAttr().Set(Vt.QuatfArray([Gf.Quatf(Gf.Rotation(Gf.Vec3d(*rng.normal(size=3)),
                                                                                  float(rng.uniform(-150, 150))
                                                                                  ).GetQuat()) for _ in driven]),
                                            float(code))
        animation.CreateTranslationsAttr().Set(Vt.Vec3fArray([Gf.Vec3f(*rng.normal(size=3)) for _ in driven]),
                                               float(code))
        animation.CreateScalesAttr().Set(Vt.Vec3hArray([Gf.Vec3h(*rng.uniform(0.5, 2, size=3)) for _ in driven]),
                                         float(code))
    UsdSkel.BindingAPI.Apply(skeleton.GetPrim()).CreateAnimationSourceRel().SetTargets([animation.GetPath()])
    stage.GetRootLayer().Save()
    assert_reads_as_usd_core(path, codes=np.arange(0, 41))


def test_the_compliance_oracle_finds_errors(tmp_path):
    """:func:`compliance_errors` is not blind: a skel:animationSource without SkelBindingAPI is an error."""
    path = tmp_path / "unbound.usda"
    stage = Usd.Stage.CreateNew(str(path))
    UsdSkel.Root.Define(stage, "/Root")
    skeleton = UsdSkel.Skeleton.Define(stage, "/Root/Skel")
    skeleton.GetPrim().CreateRelationship("skel:animationSource").SetTargets([Sdf.Path("/Root/Skel/Anim")])
    UsdSkel.Animation.Define(stage, "/Root/Skel/Anim")
    stage.SetDefaultPrim(stage.GetPrimAtPath("/Root"))
    stage.GetRootLayer().Save()
    assert compliance_errors(path)
