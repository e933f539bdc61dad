// The CLI's `tryon run adapt-body --silhouette FILE` parser (ParseSilhouetteFile in
// client/job_args.cc, file-local, so reached through ParseJobArgs): one "LEVEL FRONT_MM SIDE_MM"
// a line. The input is written to a memfd that ParseJobArgs opens by its /proc path.
#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <string>

#include "client/job_args.h"
#include "tests/fuzz/fuzz_common.h"

namespace {

int SilhouetteFd() {
  static const int fd = memfd_create("silhouette", 0);
  FUZZ_CHECK(fd >= 0, "memfd_create failed");
  return fd;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace tryon;
  const int fd = SilhouetteFd();
  FUZZ_CHECK(ftruncate(fd, 0) == 0, "ftruncate failed");
  size_t written = 0;
  while (written < size) {
    const ssize_t n = pwrite(fd, data + written, size - written, static_cast<off_t>(written));
    FUZZ_CHECK(n > 0, "pwrite failed");
    written += static_cast<size_t>(n);
  }
  const std::string path = "/proc/self/fd/" + std::to_string(fd);
  auto args = client::ParseJobArgs({"adapt-body", "--gender", "female", "--silhouette", path});
  if (!args.ok()) {
    fuzz::CheckRejection(args.status());
    return 0;
  }
  FUZZ_CHECK(args->request.has_adapt_body(), "not an adapt_body request");
  FUZZ_CHECK(args->request.adapt_body().silhouette_size() > 0, "a silhouette without levels");
  return 0;
}
