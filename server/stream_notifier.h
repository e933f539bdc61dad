#pragma once
// StreamNotifier: one thread that wakes event streams on behalf of the job workers. A worker that
// publishes a job event must not call into gRPC itself: StartWrite may do the socket write inline
// and wake the client, and on a busy machine the worker then loses its core for a scheduler slice
// (measured on a 100k-triangle transfer: 3-4 ms stalls, 5-12 ms per job outside every stage).
// Posting here costs the worker a lock and a notify.

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>

namespace tryon::server {

class StreamNotifier {
 public:
  StreamNotifier();
  // Drops the tasks still queued (their streams are gone with the server) and joins the thread.
  ~StreamNotifier();
  StreamNotifier(const StreamNotifier&) = delete;
  StreamNotifier& operator=(const StreamNotifier&) = delete;

  // Runs `task` on the notifier's thread, in posting order.
  void Post(std::function<void()> task);

 private:
  void Loop();

  std::mutex mu_;
  std::condition_variable wake_;
  std::deque<std::function<void()>> tasks_;
  bool stop_ = false;
  std::thread thread_;  // last: starts once the members above exist
};

}  // namespace tryon::server
