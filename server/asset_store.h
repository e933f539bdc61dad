#pragma once
// AssetStore: uploaded bytes by SHA-256, bounded in bytes with LRU eviction. An interface so an
// object store can replace the in-memory one when replicas scale out.

#include <memory>
#include <string>

#include "core/util/lru_cache.h"

namespace tryon::server {

class AssetStore {
 public:
  virtual ~AssetStore() = default;
  virtual void Put(const std::string& sha256, std::shared_ptr<const std::string> bytes) = 0;
  // nullptr when unknown (never uploaded, or evicted).
  virtual std::shared_ptr<const std::string> Get(const std::string& sha256) = 0;
  virtual util::CacheStats stats() const = 0;
};

class InMemoryAssetStore : public AssetStore {
 public:
  explicit InMemoryAssetStore(size_t capacity_bytes) : cache_(capacity_bytes) {}
  void Put(const std::string& sha256, std::shared_ptr<const std::string> bytes) override {
    const size_t size = bytes->size();
    cache_.Put(sha256, std::move(bytes), size);
  }
  std::shared_ptr<const std::string> Get(const std::string& sha256) override {
    return cache_.Get(sha256);
  }
  util::CacheStats stats() const override { return cache_.stats(); }

 private:
  util::LruCache<std::string, std::string> cache_;
};

}  // namespace tryon::server
