#pragma once
// AssetStore: uploaded bytes by tenant and SHA-256, bounded in bytes with LRU eviction. Each
// tenant has its own: another tenant's `asset:` reference is unknown, as if never uploaded (the
// same bytes from two tenants are kept twice; isolation over deduplication). An interface so an
// object store can replace the in-memory one when replicas scale out.

#include <memory>
#include <string>

#include "core/util/lru_cache.h"

namespace tryon::server {

class AssetStore {
 public:
  virtual ~AssetStore() = default;
  virtual void Put(const std::string& tenant, const std::string& sha256,
                   std::shared_ptr<const std::string> bytes) = 0;
  // nullptr when unknown to `tenant` (never uploaded by it, or evicted).
  virtual std::shared_ptr<const std::string> Get(const std::string& tenant,
                                                 const std::string& sha256) = 0;
  virtual util::CacheStats stats() const = 0;
};

class InMemoryAssetStore : public AssetStore {
 public:
  explicit InMemoryAssetStore(size_t capacity_bytes) : cache_(capacity_bytes) {}
  void Put(const std::string& tenant, const std::string& sha256,
           std::shared_ptr<const std::string> bytes) override {
    const size_t size = bytes->size();
    cache_.Put(Key(tenant, sha256), std::move(bytes), size);
  }
  std::shared_ptr<const std::string> Get(const std::string& tenant,
                                         const std::string& sha256) override {
    return cache_.Get(Key(tenant, sha256));
  }
  util::CacheStats stats() const override { return cache_.stats(); }

 private:
  // A tenant name has no '/' (TenantAuth), so tenant/sha keys never collide.
  static std::string Key(const std::string& tenant, const std::string& sha256) {
    return tenant.empty() ? sha256 : tenant + "/" + sha256;
  }
  util::LruCache<std::string, std::string> cache_;
};

}  // namespace tryon::server
