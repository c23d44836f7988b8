// three.js r187 as the oracle of mesh skinning (issue 27): every vertex of every mesh as three draws it.
//
// node tests/three_skin.mjs FILE.glb|FILE.gltf TIMES.json OUT.bin
//
// TIMES.json: {"animations": [[t0, t1, ...], ...]} (one list of times per animation, in file order).
// The file is loaded with three's own GLTFLoader.parse (meshopt-compressed views decoded by the
// MeshoptDecoder three ships in examples/jsm/libs); each animation is played by an AnimationMixer
// (LoopOnce, clampWhenFinished: glTF holds the last key), and at each time the scene's world matrices
// are updated and every vertex is taken from three's own Mesh/SkinnedMesh.getVertexPosition (morph
// targets, then bone transforms for a SkinnedMesh), then mesh.matrixWorld (what three draws: for a
// SkinnedMesh in its default "attached" bind mode getVertexPosition ends with bindMatrixInverse, the
// inverse of matrixWorld).
//
// OUT.bin: a little-endian uint32 header length, a JSON header {"meshes": [{"node", "primitive",
// "count"}], "animations": [times]} and then, per animation, per time, per mesh, count x 3 float64.

import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

// three's FileLoader (data: URIs of an embedded .gltf, through fetch) reports progress with the browser's
// ProgressEvent, which node lacks.
if (typeof globalThis.ProgressEvent === 'undefined') {
  globalThis.ProgressEvent = class ProgressEvent extends Event {
    constructor(type, init = {}) {
      super(type);
      Object.assign(this, { lengthComputable: false, loaded: 0, total: 0, ...init });
    }
  };
}

const here = path.dirname(fileURLToPath(import.meta.url));
const three = path.join(here, 'validator', 'node_modules', 'three');
const THREE = await import(path.join(three, 'build', 'three.module.js'));
const { GLTFLoader } = await import(path.join(three, 'examples', 'jsm', 'loaders', 'GLTFLoader.js'));
// meshoptimizer's decoder as three ships it (what a three.js page sets for EXT_meshopt_compression)
const { MeshoptDecoder } = await import(path.join(three, 'examples', 'jsm', 'libs', 'meshopt_decoder.module.js'));

const [file, timesFile, outFile] = process.argv.slice(2);
const bytes = fs.readFileSync(file);
const data = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
const wanted = JSON.parse(fs.readFileSync(timesFile, 'utf8')).animations;

const loader = new GLTFLoader();
loader.setMeshoptDecoder(MeshoptDecoder);
const gltf = await new Promise((resolve, reject) =>
  loader.parse(data, path.dirname(path.resolve(file)) + '/', resolve, reject));

const root = new THREE.Group();
for (const scene of gltf.scenes) root.add(scene);
const meshes = [];
root.traverse((object) => {
  if (!object.isMesh) return;
  const association = gltf.parser.associations.get(object) || {};
  let node = association.nodes;
  if (node === undefined && object.parent) node = (gltf.parser.associations.get(object.parent) || {}).nodes;
  meshes.push({ object, node, primitive: association.primitives ?? 0,
                count: object.geometry.attributes.position.count });
});
meshes.sort((a, b) => (a.node - b.node) || (a.primitive - b.primitive));

const header = JSON.stringify({ meshes: meshes.map(({ node, primitive, count }) => ({ node, primitive, count })),
                                animations: wanted });
const chunks = [];
const vertex = new THREE.Vector3();
const mixer = new THREE.AnimationMixer(root);
for (let a = 0; a < wanted.length; a++) {
  mixer.stopAllAction();
  const clip = gltf.animations[a];
  const action = clip ? mixer.clipAction(clip) : null;
  if (action) {
    action.setLoop(THREE.LoopOnce, 1);
    action.clampWhenFinished = true;
    action.play();
  }
  for (const time of wanted[a]) {
    if (action) {
      action.reset();
      action.play();
      mixer.setTime(time);
    }
    root.updateMatrixWorld(true);
    for (const { object, count } of meshes) {
      const out = new Float64Array(count * 3);
      for (let i = 0; i < count; i++) {
        object.getVertexPosition(i, vertex);
        vertex.applyMatrix4(object.matrixWorld);
        out[3 * i] = vertex.x; out[3 * i + 1] = vertex.y; out[3 * i + 2] = vertex.z;
      }
      chunks.push(Buffer.from(out.buffer));
    }
  }
}
const head = Buffer.from(header, 'utf8');
const length = Buffer.alloc(4);
length.writeUInt32LE(head.length);
fs.writeFileSync(outFile, Buffer.concat([length, head, ...chunks]));
