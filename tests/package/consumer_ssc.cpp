// Built against an installed henav with `find_package(henav COMPONENTS ssc)`: perception only.
#include <cstdio>
#include <string>

#include <henav/core/error.hpp>
#include <henav/ssc/context.hpp>
#include <henav/ssc/weights.hpp>
#include <henav/version.hpp>

int main() {
  henav::ssc::Context ctx;
  std::printf("henav %s ssc: best ISA %s\n", henav::kVersionString,
              std::string(henav::ssc::to_string(henav::ssc::detect_isa())).c_str());
  try {
    henav::ssc::WeightFile::from_memory({'n', 'o', 't', 'h', 'n', 'w'}, {}, "bogus");
  } catch (const henav::Error& e) {
    std::printf("rejected as expected: %s\n", e.what());
    return ctx.threads == 1 ? 0 : 1;
  }
  return 1;
}
