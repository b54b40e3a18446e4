// henav_lbscnet_parity DIR [--threads N] [--reference]: compares henav::ssc::Lbscnet with a
// fixture directory from `python3 -m lbscnet.make_fixture` stage by stage; prints the table and
// exits 0 on parity, 1 on a mismatch, 2 on a usage or load error. Used by the live torch test.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>

#include "lbscnet_parity.hpp"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s DIR [--threads N] [--reference]\n", argv[0]);
    return 2;
  }
  henav::ssc::Context ctx;
  for (int i = 2; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--threads") && i + 1 < argc) ctx.threads = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--reference")) ctx.force_reference = true;
    else {
      std::fprintf(stderr, "unknown argument %s\n", argv[i]);
      return 2;
    }
  }
  try {
    const auto rep = henav::ssc::testing::check_lbscnet_parity(argv[1], ctx);
    std::printf("%s  henav %.1f ms (threads %d%s)\n%s\n", rep.summary().c_str(), rep.total_ms, ctx.threads,
                ctx.force_reference ? ", reference kernels" : "", rep.ok ? "PARITY OK" : "PARITY FAILED");
    return rep.ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
}
