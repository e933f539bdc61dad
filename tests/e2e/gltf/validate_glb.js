#!/usr/bin/env node
// Checks .glb files with tools that are not tryon's: the Khronos glTF validator (no errors
// allowed; warnings and infos are printed) and, for KHR_draco_mesh_compression primitives,
// Google's draco3d (the decoder three.js' DRACOLoader runs), which must decode each primitive's
// buffer view to as many points and triangles as its accessors declare, inside their bounds.
//
// With FILE.glb=REF.obj, each Draco primitive's _VERTEX_ID (rounded) must name a vertex of the OBJ
// (millimetres) at the point's position (metres), within the quantization.
//
// Usage: node validate_glb.js FILE.glb[=REF.obj]...
// Prints one JSON line per file ({file, errors, warnings, infos, primitives, draco_points});
// exit 0 all valid, 1 a check failed, 77 skipped (the npm packages are not installed here).
'use strict';

const fs = require('fs');
const path = require('path');

const kSkip = 77;
let validator, draco3d;
try {
  validator = require('gltf-validator');
  draco3d = require('draco3d');
} catch (e) {
  console.log(
      `SKIPPED: gltf-validator or draco3d is not installed in ` +
      `${path.join(__dirname, 'node_modules')}; run 'npm ci --prefix ${__dirname}' ` +
      `(scripts/install-deps.sh does)`);
  process.exit(kSkip);
}

// The JSON and BIN chunks of a glTF binary (glTF 2.0 section 4.4).
function chunks(bytes) {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  if (view.getUint32(0, true) !== 0x46546C67) throw new Error('not a glb (no glTF magic)');
  const jsonLength = view.getUint32(12, true);
  const json = JSON.parse(Buffer.from(bytes.subarray(20, 20 + jsonLength)).toString('utf8'));
  const binStart = 20 + jsonLength;
  const bin = binStart + 8 <= bytes.length ?
      bytes.subarray(binStart + 8, binStart + 8 + view.getUint32(binStart, true)) :
      new Uint8Array(0);
  return {json, bin};
}

function objVertices(file) {
  const out = [];
  for (const line of fs.readFileSync(file, 'utf8').split('\n')) {
    if (line.startsWith('v ')) out.push(line.trim().split(/\s+/).slice(1, 4).map(Number));
  }
  return out;
}

function readFloats(decoderModule, decoder, dm, uniqueId, components) {
  const attribute = decoder.GetAttributeByUniqueId(dm, uniqueId);
  const count = dm.num_points() * components;
  const ptr = decoderModule._malloc(count * 4);
  decoder.GetAttributeDataArrayForAllPoints(
      dm, attribute, decoderModule.DT_FLOAT32, count * 4, ptr);
  const out = new Float32Array(decoderModule.HEAPF32.buffer, ptr, count).slice();
  decoderModule._free(ptr);
  return out;
}

let idChecked = 0;

function checkDraco(decoderModule, json, bin, problems, reference) {
  let points = 0;
  for (const mesh of json.meshes || []) {
    for (const primitive of mesh.primitives) {
      const ext = (primitive.extensions || {}).KHR_draco_mesh_compression;
      if (!ext) continue;
      const bufferView = json.bufferViews[ext.bufferView];
      const bytes = bin.subarray(
          bufferView.byteOffset || 0, (bufferView.byteOffset || 0) + bufferView.byteLength);
      const decoder = new decoderModule.Decoder();
      const dm = new decoderModule.Mesh();
      try {
        const status = decoder.DecodeArrayToMesh(
            new Int8Array(bytes.buffer, bytes.byteOffset, bytes.byteLength), bytes.byteLength, dm);
        if (!status.ok()) {
          problems.push(`draco3d: ${status.error_msg()}`);
          continue;
        }
        const position = json.accessors[primitive.attributes.POSITION];
        if (dm.num_points() !== position.count) {
          problems.push(
              `draco3d decodes ${dm.num_points()} points, POSITION says ` +
              `${position.count}`);
        }
        if (primitive.indices !== undefined &&
            dm.num_faces() * 3 !== json.accessors[primitive.indices].count) {
          problems.push(
              `draco3d decodes ${dm.num_faces()} triangles, indices say ` +
              `${json.accessors[primitive.indices].count / 3}`);
        }
        const count = dm.num_points() * 3;
        const xyz = readFloats(decoderModule, decoder, dm, ext.attributes.POSITION, 3);
        if (reference) {
          if (ext.attributes._VERTEX_ID === undefined) {
            problems.push('a Draco primitive has no _VERTEX_ID');
          } else {
            const ids = readFloats(decoderModule, decoder, dm, ext.attributes._VERTEX_ID, 1);
            let worst = 0;
            for (let p = 0; p < ids.length; ++p) {
              const v = Math.round(ids[p]);
              if (Math.abs(ids[p] - v) > 0.26 || v < 0 || v >= reference.length) {
                problems.push(`_VERTEX_ID ${ids[p]} of point ${p} names no vertex`);
                break;
              }
              for (let k = 0; k < 3; ++k) {
                worst = Math.max(worst, Math.abs(xyz[3 * p + k] - reference[v][k] / 1000));
              }
            }
            // 14-bit positions over a mesh under 2 m: steps under 0.12 mm.
            if (worst > 1.2e-4) {
              problems.push(`a point lies ${worst * 1000} mm from its _VERTEX_ID's vertex`);
            }
            idChecked += ids.length;
          }
        }
        if (position.min && position.max) {
          const slack = 1e-4;  // metres: above the quantization step of a metre-sized mesh
          for (let i = 0; i < count; ++i) {
            const k = i % 3;
            if (xyz[i] < position.min[k] - slack || xyz[i] > position.max[k] + slack) {
              problems.push(`draco3d point ${Math.floor(i / 3)} lies outside POSITION's bounds`);
              break;
            }
          }
        }
        points += dm.num_points();
      } finally {
        decoderModule.destroy(dm);
        decoderModule.destroy(decoder);
      }
    }
  }
  return points;
}

async function main() {
  const files = process.argv.slice(2);
  if (files.length === 0) {
    console.error('usage: node validate_glb.js FILE.glb...');
    return 2;
  }
  const decoderModule = await draco3d.createDecoderModule({});
  let failed = false;
  for (const arg of files) {
    const [file, referenceFile] = arg.split('=');
    const reference = referenceFile ? objVertices(referenceFile) : null;
    idChecked = 0;
    const bytes = new Uint8Array(fs.readFileSync(file));
    const report = await validator.validateBytes(bytes, {maxIssues: 50});
    const issues = report.issues;
    const problems = [];
    for (const m of issues.messages) {
      if (m.severity === 0) problems.push(`validator: ${m.code} ${m.pointer || ''} ${m.message}`);
    }
    const {json, bin} = chunks(bytes);
    const primitives = (json.meshes || []).reduce((n, m) => n + m.primitives.length, 0);
    const dracoPoints = checkDraco(decoderModule, json, bin, problems, reference);
    console.log(JSON.stringify({
      file: path.basename(file),
      errors: issues.numErrors,
      warnings: issues.numWarnings,
      infos: issues.numInfos,
      primitives,
      draco_points: dracoPoints,
      vertex_ids_checked: idChecked,
      warning_codes:
          [...new Set(issues.messages.filter((m) => m.severity === 1).map((m) => m.code))],
    }));
    if (issues.numErrors > 0 || problems.length > 0) {
      failed = true;
      for (const p of problems) console.log(`  ${file}: ${p}`);
    }
  }
  return failed ? 1 : 0;
}

main().then((code) => process.exit(code), (e) => {
  console.error(e);
  process.exit(1);
});
