// A mutated tryon.v1.JobRequest, as far as it can be taken without server/tryon_service.cc: the
// bytes are parsed with ParseFromArray (as gRPC does), then every mesh the job names goes through
// DecodeRequestMeshes (server/request_meshes.h: inline Draco decodes, assets from the pinned map
// or the decoded-mesh cache, names by role, the declared vertex and face counts checked) and
// ValidateMesh, as the job executor does; a transfer's posed sources are checked for the
// reference's topology, an adapt_body's pose.bvh is parsed and its frame posed
// (BvhGlobalTransforms).
//
// Not reached: CheckTransfer/CheckFit/CheckAdaptBody/CheckSilhouette and the output checks of
// TryonService::Admit live in an anonymous namespace of tryon_service.cc (see README.md).
// Every asset_sha256 a request names is pinned here (to a small valid mesh), as Admit would after
// finding it in the store.
//
// A custom mutator keeps inputs parseable: half the time it mutates one inline Draco mesh or the
// BVH text inside the request (then re-serialises it), otherwise the raw bytes.
#include <cstdint>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/body/bvh.h"
#include "core/mesh/draco_codec.h"
#include "core/mesh/validate.h"
#include "server/request_meshes.h"
#include "tests/fuzz/fuzz_common.h"
#include "tryon/v1/tryon.pb.h"

extern "C" size_t LLVMFuzzerMutate(uint8_t* data, size_t size, size_t max_size);

namespace tryon::fuzz {
namespace {

// The mesh every asset reference resolves to: two triangles.
const std::shared_ptr<const std::string>& AssetBytes() {
  static const auto* bytes = [] {
    mesh::TriMesh m;
    m.name = "asset";
    m.positions.resize(4, 3);
    m.positions << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
    m.faces.resize(2, 3);
    m.faces << 0, 1, 2, 0, 2, 3;
    auto encoded = mesh::EncodeDraco(m);
    FUZZ_CHECK(encoded.ok(), encoded.status().ToString());
    return new std::shared_ptr<const std::string>(
        std::make_shared<const std::string>(*std::move(encoded)));
  }();
  return *bytes;
}

// The meshes of a request, named as the job executor names them.
std::vector<server::NamedMeshInput> MeshInputs(const v1::JobRequest& request) {
  std::vector<server::NamedMeshInput> inputs;
  if (request.has_transfer()) {
    const v1::TransferJob& t = request.transfer();
    inputs.push_back({&t.source_reference(), "source_reference"});
    inputs.push_back({&t.target(), "target"});
    if (t.has_source_pattern()) inputs.push_back({&t.source_pattern(), "source_pattern"});
    if (t.has_target_pattern()) inputs.push_back({&t.target_pattern(), "target_pattern"});
    for (int i = 0; i < t.source_deformed_size(); ++i) {
      inputs.push_back({&t.source_deformed(i), t.source_deformed_size() == 1
                                                   ? std::string("source_deformed")
                                                   : absl::StrCat("source_deformed[", i, "]")});
    }
  } else if (request.has_fit()) {
    inputs.push_back({&request.fit().reference_body(), "reference_body"});
    inputs.push_back({&request.fit().garment(), "garment"});
    inputs.push_back({&request.fit().target_body(), "target_body"});
  }
  return inputs;
}

void DecodeMeshes(const v1::JobRequest& request) {
  std::vector<server::NamedMeshInput> inputs = MeshInputs(request);
  if (inputs.empty()) return;
  server::Job::AssetMap pinned;
  for (const server::NamedMeshInput& in : inputs) {
    // An empty draco or an unset source is what CheckMesh refuses; DecodeDraco refuses it too.
    if (in.input->source_case() == v1::MeshInput::kAssetSha256) {
      pinned[in.input->asset_sha256()] = AssetBytes();
    }
  }
  server::DecodedMeshCache cache(64 << 20);
  util::CancelToken cancel;
  server::DecodeStats stats;
  auto meshes = server::DecodeRequestMeshes(inputs, pinned, cache, cancel, &stats);
  if (!meshes.ok()) {
    CheckRejection(meshes.status());
    return;
  }
  FUZZ_CHECK(meshes->size() == inputs.size(), "one mesh per input");
  for (size_t i = 0; i < inputs.size(); ++i) {
    const mesh::TriMesh& m = *(*meshes)[i];
    FUZZ_CHECK(m.name == inputs[i].name, "mesh named '" + m.name + "', not " + inputs[i].name);
    const absl::Status structure = mesh::ValidateStructure(m);
    FUZZ_CHECK(structure.ok(), structure.ToString());
    if (const absl::Status s = mesh::ValidateMesh(m); !s.ok()) CheckRejection(s);
  }
  if (request.has_transfer()) {
    // The posed sources come last (MeshInputs): each against the reference, as same-topology
    // transfers check them.
    const size_t poses = static_cast<size_t>(request.transfer().source_deformed_size());
    for (size_t i = inputs.size() - poses; i < inputs.size(); ++i) {
      (void)mesh::ValidateSameTopology(*(*meshes)[0], *(*meshes)[i]);
    }
  }
}

void PoseBvh(const v1::JobRequest& request) {
  if (!request.has_adapt_body() || !request.adapt_body().pose().has_bvh()) return;
  const v1::BvhFrame& frame = request.adapt_body().pose().bvh();
  auto bvh = body::ParseBvh(frame.bvh(), "pose");
  if (!bvh.ok()) {
    CheckRejection(bvh.status());
    return;
  }
  auto transforms = body::BvhGlobalTransforms(*bvh, frame.frame());
  if (!transforms.ok()) CheckRejection(transforms.status());
}

// The byte fields a request carries (inline meshes, the BVH text).
std::vector<std::string*> ByteFields(v1::JobRequest& request) {
  std::vector<std::string*> fields;
  auto add = [&](v1::MeshInput* in) {
    if (in->source_case() == v1::MeshInput::kDraco) fields.push_back(in->mutable_draco());
  };
  if (request.has_transfer()) {
    v1::TransferJob* t = request.mutable_transfer();
    add(t->mutable_source_reference());
    add(t->mutable_target());
    for (v1::MeshInput& in : *t->mutable_source_deformed()) add(&in);
    if (t->has_source_pattern()) add(t->mutable_source_pattern());
    if (t->has_target_pattern()) add(t->mutable_target_pattern());
  } else if (request.has_fit()) {
    add(request.mutable_fit()->mutable_reference_body());
    add(request.mutable_fit()->mutable_garment());
    add(request.mutable_fit()->mutable_target_body());
  } else if (request.has_adapt_body() && request.adapt_body().pose().has_bvh()) {
    fields.push_back(request.mutable_adapt_body()->mutable_pose()->mutable_bvh()->mutable_bvh());
  }
  return fields;
}

}  // namespace
}  // namespace tryon::fuzz

extern "C" size_t LLVMFuzzerCustomMutator(uint8_t* data, size_t size, size_t max_size,
                                          unsigned int seed) {
  std::minstd_rand rng(seed);
  tryon::v1::JobRequest request;
  if (rng() % 2 == 0 && request.ParseFromArray(data, static_cast<int>(size))) {
    std::vector<std::string*> fields = tryon::fuzz::ByteFields(request);
    if (!fields.empty()) {
      std::string& field = *fields[rng() % fields.size()];
      const size_t others = size - std::min(size, field.size());
      if (max_size > others + 16) {
        const size_t room = max_size - others - 16;  // tags and lengths may grow
        const size_t old_size = std::min(field.size(), room);
        field.resize(room);
        const size_t new_size =
            LLVMFuzzerMutate(reinterpret_cast<uint8_t*>(field.data()), old_size, room);
        field.resize(new_size);
        const std::string out = request.SerializeAsString();
        if (out.size() <= max_size) {
          std::memcpy(data, out.data(), out.size());
          return out.size();
        }
      }
    }
  }
  return LLVMFuzzerMutate(data, size, max_size);
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  tryon::v1::JobRequest request;
  if (size > static_cast<size_t>(INT32_MAX) ||
      !request.ParseFromArray(data, static_cast<int>(size))) {
    return 0;
  }
  tryon::fuzz::DecodeMeshes(request);
  tryon::fuzz::PoseBvh(request);
  return 0;
}
