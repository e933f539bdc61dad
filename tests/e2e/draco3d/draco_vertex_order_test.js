#!/usr/bin/env node
// tryon's Draco output read by a decoder that is not tryon's: Google's draco3d from npm (the
// WebAssembly build three.js' DRACOLoader runs), called the way DRACOLoader calls it. Checks what
// docs/API.md promises such a decoder:
// - sequential (tryon's default): point i is vertex i of the OBJ for every vertex i, each face
//   corner is a point of its own vertex with its own uv, and the extra points seams need follow;
// - Edgebreaker: points are reordered, and the "vertex_id" attribute names each point's vertex.
// The .drc files come from the tryon CLI (`tryon convert in.obj out.drc`) on meshes this script
// writes, plus MakeHuman's base.obj with and without its uvs when the shared data is there.
//
// Usage: node draco_vertex_order_test.js TRYON_CLI WORK_DIR [DATA_DIR]
// Exit: 0 all passed, 1 a check failed, 77 skipped (draco3d not installed here).
'use strict';

const fs = require('fs');
const path = require('path');
const { execFileSync } = require('child_process');

const kSkip = 77;

let draco3d;
try {
  draco3d = require('draco3d');
} catch (e) {
  console.log(`SKIPPED: draco3d is not installed in ${path.join(__dirname, 'node_modules')}; ` +
              `run 'npm ci --prefix ${__dirname}' (scripts/install-deps.sh does)`);
  process.exit(kSkip);
}

// Vertices, uvs and triangles (fan-triangulated like tryon's reader) of an OBJ text.
function parseObj(text) {
  const v = [], vt = [], triangles = [];
  const index = (token, count) => {
    const i = parseInt(token, 10);
    return i < 0 ? count + i : i - 1;
  };
  for (const line of text.split('\n')) {
    const parts = line.trim().split(/\s+/);
    if (parts[0] === 'v') {
      v.push(parts.slice(1, 4).map(Number));
    } else if (parts[0] === 'vt') {
      vt.push(parts.slice(1, 3).map(Number));
    } else if (parts[0] === 'f') {
      const corners = parts.slice(1).map((c) => {
        const [vi, ti] = c.split('/');
        return { v: index(vi, v.length), vt: ti ? index(ti, vt.length) : -1 };
      });
      for (let i = 1; i + 1 < corners.length; ++i) {
        triangles.push([corners[0], corners[i], corners[i + 1]]);
      }
    }
  }
  return { v, vt, triangles };
}

// A 4 x 3 grid, faces listed last to first (so faces meet vertices out of their order), with a
// uv seam along the column x = 1 when `uvs`: vertices 1, 5, 9 have two uvs each.
function gridObj(uvs) {
  const lines = [];
  for (let i = 0; i < 12; ++i) {
    lines.push(`v ${0.25 * (i % 4)} ${0.5 * Math.floor(i / 4)} ${0.01 * i}`);
  }
  if (uvs) {
    for (let t = 0; t < 12; ++t) lines.push(`vt ${(t % 4) / 3} ${Math.floor(t / 4) / 2}`);
    for (let t = 0; t < 3; ++t) lines.push(`vt 0.4 ${t / 2 + 0.125}`);
  }
  const faces = [];
  for (let row = 0; row < 2; ++row) {
    for (let col = 0; col < 3; ++col) {
      const a = 4 * row + col, b = a + 1, c = a + 4, d = c + 1;
      faces.push([a, b, d], [a, d, c]);
    }
  }
  faces.reverse();
  for (const face of faces) {
    const rightOfSeam = face.some((i) => i % 4 === 2);
    const corner = (i) => {
      const t = rightOfSeam && i % 4 === 1 ? 12 + Math.floor(i / 4) : i;
      return uvs ? `${i + 1}/${t + 1}` : `${i + 1}`;
    };
    lines.push(`f ${face.map(corner).join(' ')}`);
  }
  return lines.join('\n') + '\n';
}

// The same OBJ without texture coordinates.
function withoutUvs(text) {
  return text.split('\n').filter((l) => !l.startsWith('vt ')).map((l) => {
    if (!l.startsWith('f ')) return l;
    return 'f ' + l.slice(2).trim().split(/\s+/).map((c) => {
      const [vi, , ni] = c.split('/');
      return ni ? `${vi}//${ni}` : vi;
    }).join(' ');
  }).join('\n');
}

// Decodes like three.js' DRACOLoader: DecodeArrayToMesh, then every attribute and the triangles
// read for all points at once.
function decodeDraco(module, bytes) {
  const decoder = new module.Decoder();
  const mesh = new module.Mesh();
  try {
    const status = decoder.DecodeArrayToMesh(new Int8Array(bytes.buffer, bytes.byteOffset,
                                                           bytes.byteLength),
                                             bytes.byteLength, mesh);
    if (!status.ok() || mesh.ptr === 0) throw new Error(`draco3d: ${status.error_msg()}`);
    const numPoints = mesh.num_points();
    const numFaces = mesh.num_faces();
    const readAttribute = (id, dataType) => {
      if (id < 0) return null;
      const attribute = decoder.GetAttribute(mesh, id);
      const count = numPoints * attribute.num_components();
      const ptr = module._malloc(count * 4);
      decoder.GetAttributeDataArrayForAllPoints(mesh, attribute, dataType, count * 4, ptr);
      const heap = dataType === module.DT_FLOAT32 ? module.HEAPF32 : module.HEAP32;
      const ArrayType = dataType === module.DT_FLOAT32 ? Float32Array : Int32Array;
      const out = new ArrayType(heap.buffer, ptr, count).slice();
      module._free(ptr);
      return out;
    };
    const ptr = module._malloc(numFaces * 3 * 4);
    decoder.GetTrianglesUInt32Array(mesh, numFaces * 3 * 4, ptr);
    const faces = new Uint32Array(module.HEAPU32.buffer, ptr, numFaces * 3).slice();
    module._free(ptr);
    return {
      numPoints,
      faces,
      position: readAttribute(decoder.GetAttributeId(mesh, module.POSITION), module.DT_FLOAT32),
      uv: readAttribute(decoder.GetAttributeId(mesh, module.TEX_COORD), module.DT_FLOAT32),
      vertexId: readAttribute(decoder.GetAttributeIdByMetadataEntry(mesh, 'tryon.role',
                                                                     'vertex_id'),
                              module.DT_INT32),
    };
  } finally {
    module.destroy(mesh);
    module.destroy(decoder);
  }
}

const sameFloats = (decoded, offset, expected) =>
  expected.every((x, k) => decoded[offset + k] === Math.fround(x));

// Returns the failures (strings) of a sequential file.
function checkSequential(obj, d) {
  const failures = [];
  const nv = obj.v.length;
  if (d.numPoints < nv) return [`${d.numPoints} points for ${nv} vertices`];
  let misplaced = 0, firstMisplaced = -1;
  for (let i = 0; i < nv; ++i) {
    if (!sameFloats(d.position, 3 * i, obj.v[i])) {
      if (misplaced++ === 0) firstMisplaced = i;
    }
  }
  if (misplaced > 0) {
    failures.push(`${misplaced} of ${nv} vertices are not at their own point (first: vertex ` +
                  `${firstMisplaced}); ${nv - misplaced} are`);
  }
  if (d.faces.length !== 3 * obj.triangles.length) {
    failures.push(`${d.faces.length / 3} faces for ${obj.triangles.length} triangles`);
    return failures;
  }
  let wrongCorners = 0;
  obj.triangles.forEach((triangle, f) => {
    triangle.forEach((corner, k) => {
      const p = d.faces[3 * f + k];
      let ok = sameFloats(d.position, 3 * p, obj.v[corner.v]);
      if (corner.vt >= 0) ok = ok && d.uv !== null && sameFloats(d.uv, 2 * p, obj.vt[corner.vt]);
      // A corner on one of the first nv points is on its own vertex's point.
      if (p < nv && p !== corner.v) ok = false;
      if (!ok) ++wrongCorners;
    });
  });
  if (wrongCorners > 0) {
    failures.push(`${wrongCorners} face corners on another vertex's point or uv`);
  }
  return failures;
}

// Returns the failures of an Edgebreaker file: each point holds the position of the vertex its
// vertex_id names, and every vertex has a point.
function checkEdgebreaker(obj, d) {
  if (d.vertexId === null) return ['no vertex_id attribute'];
  const nv = obj.v.length;
  const covered = new Uint8Array(nv);
  let wrong = 0;
  for (let p = 0; p < d.numPoints; ++p) {
    const v = d.vertexId[p];
    if (v < 0 || v >= nv || !sameFloats(d.position, 3 * p, obj.v[v])) {
      ++wrong;
    } else {
      covered[v] = 1;
    }
  }
  const failures = [];
  if (wrong > 0) failures.push(`${wrong} points whose position is not their vertex_id's vertex`);
  const missing = nv - covered.reduce((a, b) => a + b, 0);
  if (missing > 0) failures.push(`${missing} vertices without a point`);
  return failures;
}

async function main() {
  const [cli, workDir, dataDir] = process.argv.slice(2);
  if (!cli || !workDir) {
    console.error('usage: node draco_vertex_order_test.js TRYON_CLI WORK_DIR [DATA_DIR]');
    process.exit(2);
  }
  fs.mkdirSync(workDir, { recursive: true });
  const cases = [['grid', gridObj(false)], ['grid_with_uv_seam', gridObj(true)]];
  const baseObj = dataDir ? path.join(dataDir, 'makehuman', 'base.obj') : '';
  if (baseObj && fs.existsSync(baseObj)) {
    const text = fs.readFileSync(baseObj, 'utf8');
    cases.push(['makehuman_base', text], ['makehuman_base_without_uvs', withoutUvs(text)]);
  } else {
    const missing = baseObj || 'DATA_DIR/makehuman/base.obj';
    console.log(`note: ${missing} missing, MakeHuman cases skipped`);
  }

  const module = await draco3d.createDecoderModule({});
  let passed = 0, failed = 0;
  for (const [name, text] of cases) {
    const objPath = path.join(workDir, `${name}.obj`);
    fs.writeFileSync(objPath, text);
    const obj = parseObj(text);
    for (const mode of ['sequential', 'edgebreaker']) {
      const drcPath = path.join(workDir, `${name}.${mode}.drc`);
      const args = ['convert', objPath, drcPath];
      if (mode === 'edgebreaker') args.push('--edgebreaker');
      execFileSync(cli, args, { stdio: ['ignore', 'ignore', 'inherit'] });
      const decoded = decodeDraco(module, fs.readFileSync(drcPath));
      const failures = mode === 'sequential' ? checkSequential(obj, decoded)
                                             : checkEdgebreaker(obj, decoded);
      const what = `${name} ${mode} (${obj.v.length} vertices, ${decoded.numPoints} points)`;
      if (failures.length === 0) {
        ++passed;
        console.log(`ok ${what}`);
      } else {
        ++failed;
        console.log(`FAIL ${what}: ${failures.join('; ')}`);
      }
    }
  }
  console.log(`${passed} passed, ${failed} failed`);
  process.exit(failed === 0 ? 0 : 1);
}

main().catch((e) => {
  console.error(e);
  process.exit(1);
});
