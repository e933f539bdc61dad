#!/usr/bin/env node
// A shop backend's first tryon call, from Node: three meshes made here (a sleeve-like tube at
// rest, the same tube bent and twisted, and a thicker tube of the same mesh: another size), sent
// as Draco made with Google's draco3d (sequential, lossless), one `transfer` job over gRPC with
// @grpc/grpc-js and the published proto, its events printed as they come, the result decoded
// with draco3d and written as an OBJ. Vertex i of the result is vertex i of the target: tryon's
// sequential Draco keeps the order, so per-vertex data of the shop's own lines up.
//
// Usage: npm ci && node transfer.js [--server HOST:PORT] [--out result.obj] [--check]
//   --check: exit 1 unless the result is the target bent the same way (what CI runs).
'use strict';

const fs = require('fs');
const path = require('path');
const grpc = require('@grpc/grpc-js');
const protoLoader = require('@grpc/proto-loader');
const draco3d = require('draco3d');

function parseArgs(argv) {
  const args = { server: '127.0.0.1:50051', out: 'result.obj', check: false };
  for (let i = 0; i < argv.length; ++i) {
    if (argv[i] === '--server') args.server = argv[++i];
    else if (argv[i] === '--out') args.out = argv[++i];
    else if (argv[i] === '--check') args.check = true;
    else throw new Error(`unknown argument ${argv[i]} (see the usage at the top of transfer.js)`);
  }
  return args;
}

// A tube along y: `around` x `along` vertices (vertex (k, i) at i * around + k), radius r, mm.
function tube(around, along, radius, length) {
  const positions = [];
  for (let i = 0; i < along; ++i) {
    for (let k = 0; k < around; ++k) {
      const t = (2 * Math.PI * k) / around;
      positions.push([radius * Math.sin(t), (length * i) / (along - 1), radius * Math.cos(t)]);
    }
  }
  const faces = [];
  for (let i = 0; i + 1 < along; ++i) {
    for (let k = 0; k < around; ++k) {
      const a = i * around + k, b = i * around + ((k + 1) % around);
      const c = a + around, d = b + around;
      faces.push([a, b, d], [a, d, c]);
    }
  }
  return { positions, faces };
}

// The pose: each ring bent about z by an angle growing along the tube, and twisted about y.
function pose(p, length) {
  const s = p[1] / length, bend = 0.8 * s * s, twist = 0.5 * s;
  const x = p[0] * Math.cos(twist) + p[2] * Math.sin(twist);
  const z = -p[0] * Math.sin(twist) + p[2] * Math.cos(twist);
  return [x * Math.cos(bend) - p[1] * Math.sin(bend), x * Math.sin(bend) + p[1] * Math.cos(bend), z];
}

function encodeDraco(module, mesh) {
  const encoder = new module.Encoder();
  const builder = new module.MeshBuilder();
  const dm = new module.Mesh();
  const out = new module.DracoInt8Array();
  try {
    builder.AddFacesToMesh(dm, mesh.faces.length, new Uint32Array(mesh.faces.flat()));
    builder.AddFloatAttributeToMesh(dm, module.POSITION, mesh.positions.length, 3,
                                    new Float32Array(mesh.positions.flat()));
    // Sequential and without quantization: lossless, and point i stays vertex i.
    encoder.SetEncodingMethod(module.MESH_SEQUENTIAL_ENCODING);
    const length = encoder.EncodeMeshToDracoBuffer(dm, out);
    if (length <= 0) throw new Error('draco3d could not encode the mesh');
    const bytes = Buffer.alloc(length);
    for (let i = 0; i < length; ++i) bytes[i] = out.GetValue(i);
    return bytes;
  } finally {
    module.destroy(out);
    module.destroy(dm);
    module.destroy(builder);
    module.destroy(encoder);
  }
}

function decodePositions(module, bytes) {
  const decoder = new module.Decoder();
  const dm = new module.Mesh();
  try {
    const status = decoder.DecodeArrayToMesh(new Int8Array(bytes.buffer, bytes.byteOffset,
                                                           bytes.byteLength),
                                             bytes.byteLength, dm);
    if (!status.ok()) throw new Error(`draco3d: ${status.error_msg()}`);
    const attribute = decoder.GetAttribute(dm, decoder.GetAttributeId(dm, module.POSITION));
    const count = dm.num_points() * 3;
    const ptr = module._malloc(count * 4);
    decoder.GetAttributeDataArrayForAllPoints(dm, attribute, module.DT_FLOAT32, count * 4, ptr);
    const flat = new Float32Array(module.HEAPF32.buffer, ptr, count).slice();
    module._free(ptr);
    const positions = [];
    for (let i = 0; i < count; i += 3) positions.push([flat[i], flat[i + 1], flat[i + 2]]);
    return positions;
  } finally {
    module.destroy(dm);
    module.destroy(decoder);
  }
}

function writeObj(file, positions, faces) {
  const lines = positions.map((p) => `v ${p[0]} ${p[1]} ${p[2]}`);
  for (const f of faces) lines.push(`f ${f[0] + 1} ${f[1] + 1} ${f[2] + 1}`);
  fs.writeFileSync(file, lines.join('\n') + '\n');
}

async function main() {
  const args = parseArgs(process.argv.slice(2));
  const [encoderModule, decoderModule] =
      await Promise.all([draco3d.createEncoderModule({}), draco3d.createDecoderModule({})]);
  const length = 400;
  const source = tube(24, 20, 50, length);
  const posed = { positions: source.positions.map((p) => pose(p, length)), faces: source.faces };
  const target = tube(24, 20, 65, length);  // the next size: same mesh, wider

  const definition = protoLoader.loadSync(
      path.join(__dirname, '..', '..', 'proto', 'tryon', 'v1', 'tryon.proto'),
      { keepCase: true, longs: Number, enums: String, defaults: true });
  const tryon = grpc.loadPackageDefinition(definition).tryon.v1;
  const client = new tryon.Tryon(args.server, grpc.credentials.createInsecure());
  const request = {
    transfer: {
      source_reference: { draco: encodeDraco(encoderModule, source) },
      source_deformed: [{ draco: encodeDraco(encoderModule, posed) }],
      target: { draco: encodeDraco(encoderModule, target) },
    },
    client_tag: 'node-example',
  };

  const result = await new Promise((resolve, reject) => {
    const call = client.Run(request, { deadline: Date.now() + 60000 });
    let last = null;
    call.on('data', (event) => {
      if (event.accepted) console.log(`job ${event.job_id} accepted`);
      if (event.stage_finished) {
        console.log(`  stage ${event.stage_finished.name}: ${event.stage_finished.wall_ms.toFixed(2)} ms`);
      }
      if (event.result) last = event.result;
    });
    call.on('error', (e) => reject(new Error(`tryon: ${e.code} ${e.details}`)));
    call.on('end', () => (last ? resolve(last) : reject(new Error('tryon: no result'))));
  });

  const got = decodePositions(decoderModule, result.meshes[0].draco);
  writeObj(args.out, got, target.faces);
  console.log(`wrote ${args.out}: ${got.length} vertices (the target's ${target.positions.length}), ` +
              `run ${result.run_ms.toFixed(1)} ms`);

  if (args.check) {
    // The truth: the same pose applied to the wider tube. Deformation transfer reproduces it up
    // to the placement, so both are compared after removing their mean offset from the truth;
    // the bound is a tenth of what the target left unposed scores.
    const truth = target.positions.map((p) => pose(p, length));
    const meanDistance = (positions) => {
      const offset = [0, 1, 2].map((k) =>
        positions.reduce((s, p, i) => s + p[k] - truth[i][k], 0) / positions.length);
      let sum = 0;
      positions.forEach((p, i) => {
        sum += Math.hypot(...[0, 1, 2].map((k) => p[k] - offset[k] - truth[i][k]));
      });
      return sum / positions.length;
    };
    const error = meanDistance(got), unposed = meanDistance(target.positions);
    console.log(`mean distance to the truth (offset removed): ${error.toFixed(2)} mm ` +
                `(the target unposed: ${unposed.toFixed(2)} mm)`);
    if (got.length !== target.positions.length || !(error < 0.1 * unposed)) {
      console.error('check failed');
      process.exit(1);
    }
  }
  client.close();
}

main().catch((e) => {
  console.error(e.message);
  process.exit(1);
});
