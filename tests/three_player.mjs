// three.js itself (the `three` npm package pinned in tests/validator, r187) playing glTF files, for
// tests/three_node.py: the oracle of quatanim's `three` player.
//
//   node three_player.mjs < REQUEST > RESPONSE
//
// REQUEST: JSON {"files": [{"path": "...", "requests": [{"animation": 0 | null, "times": [...]}]}]}.
// RESPONSE: one line of JSON {"revision": "187", "files": [{"nodes": [i, ...], "names": [...],
// "results": [{"count": T}]} or {"error": "..."}]}, a newline, then per file and request the
// float64 little-endian world matrices (T, nodes, 16), each as three.js's column-major `elements`.
//
// Each file is parsed by GLTFLoader.parse (meshopt views decoded by meshoptimizer's MeshoptDecoder,
// set with setMeshoptDecoder), its default scene played by an AnimationMixer with the clip's action
// at weight 1 (LoopOnce, clamped at the end: from the last key on the last value, as glTF holds it),
// `mixer.setTime(t)` and `scene.updateMatrixWorld(true)`. Nodes are the glTF node indices
// (parser.getDependency('node', i)) that are in that scene: three.js renames nodes
// (PropertyBinding.sanitizeNodeName, unique suffixes), so they are matched by index, not by name.
// Buffers and images given by relative URIs are read from beside the file and handed over as data:
// URIs (node's fetch has no file: URLs); images are dropped (no DOM to decode them in node: they
// do not move any node).
import fs from "fs";
import path from "path";
import { fileURLToPath, pathToFileURL } from "url";

// FileLoader (which GLTFLoader uses for data: URIs) reports progress with the DOM's ProgressEvent.
if (globalThis.ProgressEvent === undefined) {
  globalThis.ProgressEvent = class ProgressEvent extends Event {
    constructor(type, init = {}) {
      super(type);
      Object.assign(this, init);
    }
  };
}

const HERE = path.dirname(fileURLToPath(import.meta.url));
const MODULES = path.join(HERE, "validator", "node_modules");
const THREE = await import(pathToFileURL(path.join(MODULES, "three", "build", "three.module.js")));
const { GLTFLoader } = await import(pathToFileURL(path.join(MODULES, "three", "examples", "jsm", "loaders",
  "GLTFLoader.js")));
const { MeshoptDecoder } = await import(pathToFileURL(path.join(MODULES, "meshoptimizer", "meshopt_decoder.mjs")));
await MeshoptDecoder.ready;

function glbParts(bytes) {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  let offset = 12;
  let json = null;
  let bin = null;
  while (offset + 8 <= bytes.length) {
    const length = view.getUint32(offset, true);
    const type = view.getUint32(offset + 4, true);
    const chunk = bytes.subarray(offset + 8, offset + 8 + length);
    if (type === 0x4e4f534a) json = JSON.parse(Buffer.from(chunk).toString("utf8"));
    else if (type === 0x004e4942) bin = chunk;
    offset += 8 + length;
  }
  return { json, bin };
}

function glb(json, bin) {
  const pad = (buffer, byte) => Buffer.concat([buffer, Buffer.alloc((4 - (buffer.length % 4)) % 4, byte)]);
  const text = pad(Buffer.from(JSON.stringify(json), "utf8"), 0x20);
  const chunks = [text, bin === null ? null : pad(Buffer.from(bin), 0)].filter((c) => c !== null);
  const types = [0x4e4f534a, 0x004e4942];
  const total = 12 + chunks.reduce((sum, c) => sum + 8 + c.length, 0);
  const out = Buffer.alloc(total);
  out.writeUInt32LE(0x46546c67, 0);
  out.writeUInt32LE(2, 4);
  out.writeUInt32LE(total, 8);
  let offset = 12;
  chunks.forEach((chunk, i) => {
    out.writeUInt32LE(chunk.length, offset);
    out.writeUInt32LE(types[i], offset + 4);
    chunk.copy(out, offset + 8);
    offset += 8 + chunk.length;
  });
  return out;
}

// The file as GLTFLoader.parse reads it in node: relative buffer URIs inlined, images dropped.
function prepare(file) {
  const bytes = fs.readFileSync(file);
  const binary = bytes.subarray(0, 4).toString("latin1") === "glTF";
  const { json, bin } = binary ? glbParts(bytes) : { json: JSON.parse(bytes.toString("utf8")), bin: null };
  for (const buffer of json.buffers || []) {
    if (typeof buffer.uri === "string" && !buffer.uri.startsWith("data:")) {
      const data = fs.readFileSync(path.join(path.dirname(file), decodeURIComponent(buffer.uri)));
      buffer.uri = "data:application/octet-stream;base64," + data.toString("base64");
    }
  }
  delete json.images;
  delete json.textures;
  for (const material of json.materials || []) {
    for (const key of Object.keys(material)) {
      if (key.endsWith("Texture")) delete material[key];
    }
    if (material.pbrMetallicRoughness) {
      delete material.pbrMetallicRoughness.baseColorTexture;
      delete material.pbrMetallicRoughness.metallicRoughnessTexture;
    }
    delete material.extensions;
  }
  const out = glb(json, bin);
  return out.buffer.slice(out.byteOffset, out.byteOffset + out.byteLength);
}

async function load(file) {
  const loader = new GLTFLoader();
  loader.setMeshoptDecoder(MeshoptDecoder);
  return await new Promise((resolve, reject) => loader.parse(prepare(file), "", resolve, reject));
}

function inScene(object, scene) {
  for (let o = object; o !== null; o = o.parent) if (o === scene) return true;
  return false;
}

async function play(file, requests) {
  const gltf = await load(file);
  const scene = gltf.scene;
  const count = (gltf.parser.json.nodes || []).length;
  const nodes = [];
  const objects = [];
  for (let i = 0; i < count; i++) {
    const object = await gltf.parser.getDependency("node", i);
    if (inScene(object, scene)) {
      nodes.push(i);
      objects.push(object);
    }
  }
  const mixer = new THREE.AnimationMixer(scene);
  const outputs = [];
  const results = [];
  for (const request of requests) {
    const times = request.times;
    const out = new Float64Array(times.length * objects.length * 16);
    let action = null;
    if (request.animation !== null && request.animation !== undefined) {
      const clip = gltf.animations[request.animation];
      if (clip === undefined) throw new Error(`${file} has no animation ${request.animation}`);
      action = mixer.clipAction(clip);
      action.setLoop(THREE.LoopOnce, 1);
      action.clampWhenFinished = true;
      action.play();
    }
    times.forEach((t, k) => {
      if (action !== null) {
        action.reset();
        mixer.setTime(t);
      }
      scene.updateMatrixWorld(true);
      objects.forEach((object, j) => out.set(object.matrixWorld.elements, (k * objects.length + j) * 16));
    });
    if (action !== null) {
      action.stop();
      mixer.uncacheAction(action.getClip());
    }
    outputs.push(Buffer.from(out.buffer));
    results.push({ count: times.length });
  }
  return { header: { nodes, names: objects.map((o) => o.name), results }, outputs };
}

const request = JSON.parse(fs.readFileSync(0, "utf8"));
const headers = [];
const payload = [];
for (const item of request.files) {
  try {
    const { header, outputs } = await play(item.path, item.requests);
    headers.push(header);
    payload.push(...outputs);
  } catch (error) {
    headers.push({ error: String(error && error.stack ? error.stack : error) });
  }
}
process.stdout.write(JSON.stringify({ revision: THREE.REVISION, files: headers }) + "\n");
for (const chunk of payload) process.stdout.write(chunk);
