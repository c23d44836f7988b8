"""Write ``samples/shot.usda``: a small animated USD shot, authored with usd-core alone (not quatanim).

``python samples/make_usd_sample.py [OUT]`` (needs ``pip install 'quatanim[usd]'``). The stage is
what a DCC might export, with the cases quatanim's USD reader has to get right:

- centimetres (``metersPerUnit = 0.01``) and +Z up, 24 time codes per second, frames 0-48;
- ``/Shot/Character``: a ``SkelRoot`` with a five-joint ``Skeleton`` whose ``SkelAnimation`` lists
  its joints in another order than the skeleton and leaves ``hips/leg_r`` undriven (it keeps its
  ``restTransforms``); rotations sampled sparsely (every 12 frames: usd-core slerps between),
  the hips' translation at frames 0 and 48 only;
- ``/Shot/Turntable``: an ``Xform`` turning about +Z through 360° with samples every 24 frames
  (180° apart: the way round is usd-core's angle interpolation, not a slerp), a ``rotateXYZ`` tilt and
  a ``scale``.

The tests author their own stages; this one is for the manual's examples (``docs/guides/usd.md``).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

#: Joint tokens of the skeleton (parents first) and their rest offsets in centimetres.
JOINTS = {"hips": (0.0, 0.0, 95.0), "hips/spine": (0.0, 0.0, 20.0), "hips/spine/head": (0.0, 0.0, 45.0),
          "hips/leg_l": (10.0, 0.0, -5.0), "hips/leg_r": (-10.0, 0.0, -5.0)}
#: The animation's joints: another order, without hips/leg_r.
ANIMATED = ["hips/spine/head", "hips", "hips/leg_l", "hips/spine"]


def build(path: str):
    """Author the shot at ``path`` (any USD suffix) and save it; returns the stage."""
    from pxr import Gf, Sdf, Usd, UsdGeom, UsdSkel, Vt

    stage = Usd.Stage.CreateNew(str(path))
    stage.SetTimeCodesPerSecond(24)
    stage.SetFramesPerSecond(24)
    stage.SetStartTimeCode(0)
    stage.SetEndTimeCode(48)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 0.01)
    shot = UsdGeom.Xform.Define(stage, "/Shot")
    stage.SetDefaultPrim(shot.GetPrim())

    root = UsdSkel.Root.Define(stage, "/Shot/Character")
    root.AddTranslateOp().Set(Gf.Vec3d(0.0, 50.0, 0.0))
    skeleton = UsdSkel.Skeleton.Define(stage, "/Shot/Character/Skeleton")
    skeleton.CreateJointsAttr(list(JOINTS))
    rest = [Gf.Matrix4d(1.0).SetTranslate(Gf.Vec3d(*offset)) for offset in JOINTS.values()]
    skeleton.CreateRestTransformsAttr(Vt.Matrix4dArray(rest))
    world, bind = {}, []
    for token, offset in JOINTS.items():
        parent = token.rpartition("/")[0]
        world[token] = tuple(a + b for a, b in zip(world.get(parent, (0.0, 0.0, 0.0)), offset))
        bind.append(Gf.Matrix4d(1.0).SetTranslate(Gf.Vec3d(*world[token])))
    skeleton.CreateBindTransformsAttr(Vt.Matrix4dArray(bind))

    animation = UsdSkel.Animation.Define(stage, "/Shot/Character/Skeleton/Walk")
    animation.CreateJointsAttr(ANIMATED)
    rotations = animation.CreateRotationsAttr()
    for frame in range(0, 49, 12):
        phase = 2.0 * math.pi * frame / 48.0
        angles = {"hips/spine/head": ((0, 0, 1), 25 * math.sin(phase)), "hips": ((0, 0, 1), 10 * math.sin(phase)),
                  "hips/leg_l": ((1, 0, 0), 30 * math.sin(phase)), "hips/spine": ((0, 1, 0), 8 * math.cos(phase))}
        quats = [Gf.Quatf(Gf.Rotation(Gf.Vec3d(*angles[j][0]), angles[j][1]).GetQuat()) for j in ANIMATED]
        rotations.Set(Vt.QuatfArray(quats), frame)
    translations = animation.CreateTranslationsAttr()
    for frame, forward in ((0, 0.0), (48, 120.0)):
        values = [JOINTS[j] for j in ANIMATED]
        values[1] = (0.0, forward, 95.0)
        translations.Set(Vt.Vec3fArray([Gf.Vec3f(*v) for v in values]), frame)
    animation.CreateScalesAttr(Vt.Vec3hArray([Gf.Vec3h(1.0, 1.0, 1.0)] * len(ANIMATED)))
    binding = UsdSkel.BindingAPI.Apply(skeleton.GetPrim())
    binding.CreateAnimationSourceRel().SetTargets([Sdf.Path(animation.GetPath())])

    turntable = UsdGeom.Xform.Define(stage, "/Shot/Turntable")
    turntable.AddTranslateOp().Set(Gf.Vec3d(150.0, 0.0, 0.0))
    spin = turntable.AddRotateZOp()
    for frame in (0, 24, 48):
        spin.Set(7.5 * frame, frame)
    turntable.AddRotateXYZOp().Set(Gf.Vec3f(5.0, 0.0, 0.0))
    turntable.AddScaleOp().Set(Gf.Vec3f(2.0, 2.0, 2.0))
    stage.GetRootLayer().Save()
    return stage


if __name__ == "__main__":
    build(sys.argv[1] if len(sys.argv) > 1 else str(Path(__file__).with_name("shot.usda")))
