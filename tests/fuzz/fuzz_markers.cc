// ParseMarkerFile (core/correspondence/marker_file.h), the CLI's `transfer --markers FILE`.
#include <cstdint>

#include "core/correspondence/marker_file.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace tryon;
  auto markers = correspondence::ParseMarkerFile(fuzz::AsText(data, size), "fuzz.txt");
  if (!markers.ok()) {
    fuzz::CheckRejection(markers.status());
    return 0;
  }
  FUZZ_CHECK(!markers->empty(), "an empty marker list was accepted");
  for (const correspondence::Marker& m : *markers) {
    FUZZ_CHECK(m.source >= 0 && m.target >= 0, "a negative marker index was accepted");
  }
  return 0;
}
