#include "server/stream_notifier.h"

#include <utility>

namespace tryon::server {

StreamNotifier::StreamNotifier() : thread_([this] { Loop(); }) {}

StreamNotifier::~StreamNotifier() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
    tasks_.clear();
  }
  wake_.notify_one();
  thread_.join();
}

void StreamNotifier::Post(std::function<void()> task) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (stop_) return;
    tasks_.push_back(std::move(task));
  }
  wake_.notify_one();
}

void StreamNotifier::Loop() {
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    wake_.wait(lock, [this] { return stop_ || !tasks_.empty(); });
    if (stop_) return;
    std::function<void()> task = std::move(tasks_.front());
    tasks_.pop_front();
    lock.unlock();
    task();
    task = nullptr;  // release what it holds before sleeping
    lock.lock();
  }
}

}  // namespace tryon::server
