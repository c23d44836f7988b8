// meshoptimizer's own codec (the npm package pinned in tests/validator) for tests/meshopt_node.py.
//
//   node meshopt_node.js < REQUEST > RESPONSE
//
// REQUEST: one line of JSON {"op": ..., "items": [{..., "length": n}, ...]}, a newline, then each
// item's input bytes one after the other. RESPONSE: one line of JSON {"version": ..., "simd": ...,
// "items": [{"length": n} or {"error": "..."}]}, a newline, then each item's output bytes.
//
// op "decode": items {count, stride, mode, filter}; input the compressed view; output
//   MeshoptDecoder.decodeGltfBuffer's bytes (the WebAssembly decoder three.js runs, SIMD build
//   where WebAssembly SIMD is available, as it is in node).
// op "encode_filter": items {filter, count, stride, bits, mode?}; input float32 values (4 per
//   element for OCTAHEDRAL/QUATERNION/COLOR, stride / 4 for EXPONENTIAL); output
//   MeshoptEncoder.encodeFilter{Oct,Quat,Exp,Color}'s bytes.
// op "encode": items {count, stride, mode, version, level?}; input the elements; output
//   MeshoptEncoder.encodeVertexBufferLevel (ATTRIBUTES) / encodeGltfBuffer's bytes.
//
// A request with "scalar": true decodes with the build without SIMD instead.
// One process serves many items: starting node and compiling the WebAssembly dominate a call.
"use strict";
const fs = require("fs");
const path = require("path");
const { pathToFileURL } = require("url");

const PACKAGE = path.join(__dirname, "validator", "node_modules", "meshoptimizer");

function readAll() {
  const chunks = [];
  const buffer = Buffer.alloc(1 << 20);
  for (;;) {
    let n;
    try {
      n = fs.readSync(0, buffer, 0, buffer.length, null);
    } catch (error) {
      if (error.code === "EAGAIN") continue;
      if (error.code === "EOF") break;
      throw error;
    }
    if (n === 0) break;
    chunks.push(Buffer.from(buffer.subarray(0, n)));
  }
  return Buffer.concat(chunks);
}

function bytes(view) {
  return new Uint8Array(view.buffer, view.byteOffset, view.byteLength);
}

function run(op, item, input, decoder, encoder) {
  if (op === "decode") {
    const target = new Uint8Array(item.count * item.stride);
    decoder.decodeGltfBuffer(target, item.count, item.stride, input, item.mode, item.filter);
    return target;
  }
  if (op === "encode_filter") {
    const floats = new Float32Array(input.buffer);
    const name = { OCTAHEDRAL: "encodeFilterOct", QUATERNION: "encodeFilterQuat", EXPONENTIAL: "encodeFilterExp",
                   COLOR: "encodeFilterColor" }[item.filter];
    if (!name) throw new Error(`unknown filter ${item.filter}`);
    return encoder[name](floats, item.count, item.stride, item.bits, item.mode);
  }
  if (op === "encode") {
    if (item.mode === "ATTRIBUTES") {
      return encoder.encodeVertexBufferLevel(input, item.count, item.stride, item.level ?? 2, item.version ?? 0);
    }
    return encoder.encodeGltfBuffer(input, item.count, item.stride, item.mode, item.version ?? 0);
  }
  throw new Error(`unknown op ${op}`);
}

(async () => {
  const data = readAll();
  const newline = data.indexOf(10);
  const request = JSON.parse(data.subarray(0, newline).toString("utf8"));
  // "scalar": true loads the decoder's build without SIMD (what runs where WebAssembly SIMD is missing),
  // by having WebAssembly.validate refuse the decoder's SIMD probe while the module loads.
  const validate = WebAssembly.validate;
  if (request.scalar) WebAssembly.validate = () => false;
  const { MeshoptDecoder } = await import(pathToFileURL(path.join(PACKAGE, "meshopt_decoder.mjs")));
  WebAssembly.validate = validate;
  const { MeshoptEncoder } = await import(pathToFileURL(path.join(PACKAGE, "meshopt_encoder.js")));
  await MeshoptDecoder.ready;
  await MeshoptEncoder.ready;
  const version = JSON.parse(fs.readFileSync(path.join(PACKAGE, "package.json"), "utf8")).version;
  const results = [];
  const outputs = [];
  let offset = newline + 1;
  for (const item of request.items) {
    const input = new Uint8Array(item.length); // a fresh buffer: the encoders view it as wider arrays
    input.set(data.subarray(offset, offset + item.length));
    offset += item.length;
    try {
      const output = bytes(run(request.op, item, input, MeshoptDecoder, MeshoptEncoder));
      results.push({ length: output.length });
      outputs.push(Buffer.from(output));
    } catch (error) {
      results.push({ error: String(error && error.message ? error.message : error) });
    }
  }
  // The decoder picks its SIMD build when WebAssembly.validate accepts a SIMD module (meshopt_decoder.mjs).
  // A module of one function returning a v128 constant: valid exactly where WebAssembly SIMD is.
  const simd = !request.scalar && WebAssembly.validate(new Uint8Array([0, 97, 115, 109, 1, 0, 0, 0, 1, 5, 1, 96, 0, 1, 123, 3, 2, 1, 0,
                                                    10, 22, 1, 20, 0, 253, 12, ...new Array(16).fill(0), 11]));
  process.stdout.write(JSON.stringify({ version, simd, items: results }) + "\n");
  for (const output of outputs) process.stdout.write(output);
})().catch((error) => {
  process.stderr.write(String(error && error.stack ? error.stack : error) + "\n");
  process.exit(1);
});
