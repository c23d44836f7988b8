"""Build the glTF test corpus in this directory: files shaped like the ones quatanim meets in the wild.

    .venv/bin/python tests/corpus/make_corpus.py      # needs gltfpack (make install puts it in tests/validator)

The files are committed; this script is how they were made. gltfpack (1.3.0, pinned in
tests/validator/package.json) turns the bundled samples into what web and game pipelines ship;
the other files are assembled straight from the glTF layout with ``samples/make_samples.py``'s
builder, not with quatanim.

=========================  =====================================================================
file                       what it is
=========================  =====================================================================
rig_plain.glb              ``gltfpack`` of samples/rig.glb (skinned, two animations):
                           quantised mesh and animation data (KHR_mesh_quantization), uncompressed
rig_c.glb                  ``gltfpack -c``: the same, EXT_meshopt_compression ATTRIBUTES and
                           TRIANGLES views without filters, data-less fallback buffer
rig_cc.glb                 ``gltfpack -cc``: plus the OCTAHEDRAL, QUATERNION and EXPONENTIAL filters
rig_khr.glb                ``gltfpack -cc -ce khr``: KHR_meshopt_compression (bitstream version 1,
                           and its filters), read as meshoptimizer decodes it
multi_plain.glb            ``gltfpack`` of samples/multi_animation.glb (four animations)
multi_c.glb, multi_cc.glb  ``-c`` and ``-cc`` of it
pointer.gltf               KHR_animation_pointer channels: a node rotation, a material colour
                           (LINEAR), a camera field of view (STEP), a light intensity
                           (CUBICSPLINE), next to a core translation channel
sparse_quantized.glb       normalized SHORT rotation outputs with sparse substitutions, normalized
                           BYTE outputs at a byteOffset inside their view (STEP)
=========================  =====================================================================

``*_plain`` files have the same quantisation as their compressed twins: decoding ``rig_c.glb``
must give exactly the accessors of ``rig_plain.glb`` (``-c`` is lossless; ``-cc``'s filters are not).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
GLTFPACK = os.path.join(ROOT, "tests", "validator", "node_modules", ".bin", "gltfpack")
sys.path.insert(0, os.path.join(ROOT, "samples"))

from make_samples import BYTE, SHORT, USHORT, Builder, axis_angle_xyzw, xyzw_multiply  # noqa: E402

#: corpus file -> (sample, gltfpack flags)
PACKED = {
    "rig_plain.glb": ("rig.glb", []),
    "rig_c.glb": ("rig.glb", ["-c"]),
    "rig_cc.glb": ("rig.glb", ["-cc"]),
    "rig_khr.glb": ("rig.glb", ["-cc", "-ce", "khr"]),
    "multi_plain.glb": ("multi_animation.glb", []),
    "multi_c.glb": ("multi_animation.glb", ["-c"]),
    "multi_cc.glb": ("multi_animation.glb", ["-cc"]),
}


def packed() -> list[str]:
    for name, (sample, flags) in PACKED.items():
        subprocess.run([GLTFPACK, "-i", os.path.join(ROOT, "samples", sample), "-o", os.path.join(HERE, name),
                        *flags], check=True, capture_output=True)
    return list(PACKED)


def pointer() -> list[str]:
    """KHR_animation_pointer channels to a node, a material, a camera and a light."""
    b = Builder()
    material = b.add("materials", {"name": "paint", "pbrMetallicRoughness": {
        "baseColorFactor": [0.8, 0.2, 0.2, 1.0], "metallicFactor": 0.0}})
    mesh = b.box_mesh("block", size=(0.4, 0.4, 0.4), material=material)
    b.add("nodes", {"name": "block", "mesh": mesh})
    b.add("nodes", {"name": "spinner", "mesh": mesh, "translation": [1.0, 0.0, 0.0]})
    b.add("cameras", {"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.05, "aspectRatio": 1.5}})
    b.add("nodes", {"name": "camera", "camera": 0, "translation": [0.0, 0.5, 4.0]})
    b.doc["extensions"] = {"KHR_lights_punctual": {"lights": [{"type": "point", "intensity": 5.0,
                                                               "color": [1.0, 0.9, 0.8]}]}}
    b.add("nodes", {"name": "lamp", "translation": [0.0, 2.0, 1.0],
                    "extensions": {"KHR_lights_punctual": {"light": 0}}})
    b.doc["scenes"] = [{"nodes": [0, 1, 2, 3]}]
    b.doc["scene"] = 0
    b.doc["extensionsUsed"] = ["KHR_animation_pointer", "KHR_lights_punctual"]
    animation = {"name": "show"}

    def pointer_channel(target: str, times, outputs, interpolation="LINEAR"):
        sampler = b.sampler(animation, times, outputs, interpolation)
        animation.setdefault("channels", []).append({"sampler": sampler, "target": {
            "path": "pointer", "extensions": {"KHR_animation_pointer": {"pointer": target}}}})

    t = np.linspace(0.0, 2.0, 5)
    pointer_channel("/nodes/1/rotation", t, axis_angle_xyzw([0, 1, 0], np.linspace(0.0, 1.5 * np.pi, 5)))
    colours = np.array([[0.8, 0.2, 0.2, 1.0], [0.2, 0.8, 0.2, 1.0], [0.2, 0.2, 0.8, 0.5], [0.9, 0.9, 0.1, 1.0],
                        [0.8, 0.2, 0.2, 1.0]])
    pointer_channel("/materials/0/pbrMetallicRoughness/baseColorFactor", t, colours)
    pointer_channel("/cameras/0/perspective/yfov", np.array([0.0, 0.7, 1.4]), np.array([0.8, 0.5, 1.1]), "STEP")
    light_times = np.array([0.0, 1.0, 1.75])
    intensity = np.array([[0.0], [5.0], [2.0]])
    tangents = np.array([[0.0], [-3.0], [4.0]])
    cubic = np.stack([tangents, intensity, tangents], axis=1).reshape(-1, 1)
    cubic[0] = cubic[-1] = 0.0
    pointer_channel("/extensions/KHR_lights_punctual/lights/0/intensity", light_times, cubic, "CUBICSPLINE")
    b.channel(animation, 0, "translation", np.array([0.0, 0.5, 2.0]), np.array([[0, 0, 0], [0, 0.6, 0], [0, 0, 0]]))
    b.add("animations", animation)
    return b.save_gltf("pointer.gltf", external_bin=False)


def sparse_quantized() -> list[str]:
    """Normalized SHORT rotations with sparse substitutions; normalized BYTE rotations at an offset."""
    b = Builder()
    mesh = b.box_mesh("bar", size=(0.1, 0.1, 1.0), center=(0.0, 0.0, 0.5))
    for name, x in (("short", -0.5), ("byte", 0.5)):
        b.add("nodes", {"name": name, "mesh": mesh, "translation": [x, 0.0, 0.0]})
    b.doc["scenes"] = [{"nodes": [0, 1]}]
    b.doc["scene"] = 0
    animation = {"name": "wobble"}
    t = np.linspace(0.0, 1.6, 9)
    keys = xyzw_multiply(axis_angle_xyzw([0, 1, 0], np.linspace(0.0, np.pi, 9)),
                         axis_angle_xyzw([1, 0, 0], 0.3 * np.sin(np.linspace(0.0, 2 * np.pi, 9))))
    short = b.sampler(animation, t, np.round(keys * 32767), component=SHORT, normalized=True)
    changed = np.array([3, 6], dtype=np.uint16)
    replacement = np.round(axis_angle_xyzw([0, 0, 1], [0.9, -0.6]) * 32767).astype("<i2")
    b.doc["accessors"][animation["samplers"][short]["output"]]["sparse"] = {
        "count": 2, "indices": {"bufferView": b.view(changed.tobytes()), "componentType": USHORT},
        "values": {"bufferView": b.view(replacement.tobytes())}}
    animation.setdefault("channels", []).append({"sampler": short, "target": {"node": 0, "path": "rotation"}})
    # BYTE rotations at a byteOffset inside their view (after 4 unrelated bytes).
    data = np.concatenate([np.zeros(4, np.int8), np.round(keys * 127).astype(np.int8).ravel()])
    output = b.add("accessors", {"bufferView": b.view(data.tobytes()), "byteOffset": 4, "componentType": BYTE,
                                 "normalized": True, "count": t.size, "type": "VEC4"})
    times = animation["samplers"][short]["input"]
    animation["samplers"].append({"input": times, "interpolation": "STEP", "output": output})
    animation["channels"].append({"sampler": len(animation["samplers"]) - 1, "target": {"node": 1, "path": "rotation"}})
    b.add("animations", animation)
    return b.save_glb("sparse_quantized.glb")


def main() -> None:
    import make_samples

    make_samples.HERE = HERE  # the builder writes beside this script
    for make in (packed, pointer, sparse_quantized):
        for name in make():
            print(os.path.join("tests", "corpus", name))
    with open(os.path.join(HERE, "pointer.gltf")) as stream:
        json.load(stream)  # sanity: the JSON is well formed


if __name__ == "__main__":
    main()
