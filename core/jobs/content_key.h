#pragma once
// A 128-bit content key for caches that cannot afford to keep their inputs to compare them
// (prefactored systems, correspondences, prepared relaxations): every byte a result depends on
// goes into the builder.

#include <array>
#include <cstdint>
#include <cstring>
#include <functional>
#include <string>
#include <string_view>

#include "core/mesh/tri_mesh.h"

namespace tryon::jobs {

using ContentKey = std::array<uint64_t, 2>;
struct ContentKeyHash {
  size_t operator()(const ContentKey& k) const { return k[0] ^ (k[1] * 31); }
};

// Two independent 64-bit hashes over the same byte stream: the standard library's, and a
// multiply-rotate hash over 8-byte words, so a collision needs both to collide.
class ContentKeyBuilder {
 public:
  void Bytes(const void* data, size_t size) {
    const std::string_view bytes(static_cast<const char*>(data), size);
    key_[0] = (key_[0] ^ std::hash<std::string_view>{}(bytes)) * 0x100000001B3ull + size;
    uint64_t h = key_[1] ^ (size * 0x9E3779B97F4A7C15ull);
    size_t i = 0;
    for (; i + 8 <= size; i += 8) {
      uint64_t word;
      std::memcpy(&word, bytes.data() + i, 8);
      h = (h ^ (word * 0xC2B2AE3D27D4EB4Full)) * 0x9E3779B97F4A7C15ull;
      h = (h << 31) | (h >> 33);
    }
    for (; i < size; ++i) h = (h ^ static_cast<unsigned char>(bytes[i])) * 0x100000001B3ull;
    key_[1] = h;
  }
  void Number(double v) { Bytes(&v, sizeof(v)); }
  void Text(const std::string& s) {
    Number(static_cast<double>(s.size()));
    Bytes(s.data(), s.size());
  }
  template <typename M>
  void Matrix(const M& m) {
    Number(static_cast<double>(m.rows()));
    Number(static_cast<double>(m.cols()));
    Bytes(m.data(), sizeof(typename M::Scalar) * m.size());
  }
  void Mesh(const mesh::TriMesh* m) {
    if (m == nullptr) {
      Number(-1);
      return;
    }
    Matrix(m->positions);
    Matrix(m->faces);
    Matrix(m->uvs);
    Matrix(m->uv_faces);
    Bytes(m->face_labels.data(), sizeof(int32_t) * m->face_labels.size());
    for (const std::string& name : m->label_names) Text(name);
  }
  ContentKey key() const { return key_; }

 private:
  ContentKey key_{0x243F6A8885A308D3ull, 0x13198A2E03707344ull};
};

}  // namespace tryon::jobs
