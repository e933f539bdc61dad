// DecodeTemplate (core/body/template_file.h) on arbitrary bytes: a body template is one Draco file
// whose metadata holds the skeleton as JSON and whose attributes hold the skin weights. A decoded
// template must pass ValidateBodyTemplate, be usable (template_use.h), and re-encode.
// fuzz_template_json reaches the skeleton JSON and the weights more directly.
#include <cstdint>

#include "tests/fuzz/template_use.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace tryon;
  auto body = body::DecodeTemplate(fuzz::AsText(data, size), "fuzz");
  if (!body.ok()) {
    fuzz::CheckRejection(body.status());
    return 0;
  }
  fuzz::UseTemplate(*body);
  return 0;
}
