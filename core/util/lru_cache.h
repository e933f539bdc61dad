#pragma once
// A thread-safe LRU cache bounded in bytes, for values shared by pointer (decoded assets,
// prefactored systems). Each entry declares its size; inserting evicts the least recently used
// entries until the total fits. Hit/miss/eviction counts are kept for the metrics exporter.

#include <cstddef>
#include <cstdint>
#include <list>
#include <memory>
#include <mutex>
#include <unordered_map>
#include <utility>

namespace tryon::util {

struct CacheStats {
  uint64_t hits = 0;
  uint64_t misses = 0;
  uint64_t evictions = 0;
  size_t bytes = 0;
  size_t entries = 0;
  size_t capacity_bytes = 0;
};

template <typename Key, typename Value, typename Hash = std::hash<Key>>
class LruCache {
 public:
  explicit LruCache(size_t capacity_bytes) : capacity_bytes_(capacity_bytes) {}

  // The value for `key`, or nullptr (counted as a miss) when absent.
  std::shared_ptr<const Value> Get(const Key& key) {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = index_.find(key);
    if (it == index_.end()) {
      ++stats_.misses;
      return nullptr;
    }
    ++stats_.hits;
    order_.splice(order_.begin(), order_, it->second);
    return it->second->value;
  }

  // Inserts or replaces. A value larger than the whole capacity is not kept.
  void Put(const Key& key, std::shared_ptr<const Value> value, size_t bytes) {
    std::lock_guard<std::mutex> lock(mu_);
    if (auto it = index_.find(key); it != index_.end()) EraseLocked(it->second);
    if (bytes > capacity_bytes_) return;
    order_.push_front(Entry{key, std::move(value), bytes});
    index_[key] = order_.begin();
    stats_.bytes += bytes;
    while (stats_.bytes > capacity_bytes_ && !order_.empty()) {
      EraseLocked(std::prev(order_.end()));
      ++stats_.evictions;
    }
  }

  CacheStats stats() const {
    std::lock_guard<std::mutex> lock(mu_);
    CacheStats s = stats_;
    s.entries = order_.size();
    s.capacity_bytes = capacity_bytes_;
    return s;
  }

 private:
  struct Entry {
    Key key;
    std::shared_ptr<const Value> value;
    size_t bytes;
  };
  using Iterator = typename std::list<Entry>::iterator;

  void EraseLocked(Iterator it) {
    stats_.bytes -= it->bytes;
    index_.erase(it->key);
    order_.erase(it);
  }

  const size_t capacity_bytes_;
  mutable std::mutex mu_;
  std::list<Entry> order_;  // most recent first
  std::unordered_map<Key, Iterator, Hash> index_;
  CacheStats stats_;
};

}  // namespace tryon::util
