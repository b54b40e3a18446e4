// `henav info <weights> [--verify]`: validate a weight file and print its header, metadata and
// tensor table. Without --verify the CRCs are skipped (every structural rule is still checked);
// a henav::Error propagates to main(), which prints it and exits 2.
#include <algorithm>
#include <cstdio>
#include <memory>
#include <string>

#include "cli_common.hpp"
#include "henav/ssc/weights.hpp"

namespace henav::cli {
namespace {

struct InfoArgs {
  std::string path;
  bool verify = false;
};

void run_info(const InfoArgs& args) {
  ssc::ReadOptions options;
  options.verify_checksums = args.verify;
  const ssc::WeightFile wf = ssc::WeightFile::open(args.path, options);
  const ssc::WeightHeader& h = wf.header();

  std::printf("file      %s\n", args.path.c_str());
  std::printf("format    henav weights v%u.%u, %llu bytes, header %u bytes\n", h.version_major,
              h.version_minor, static_cast<unsigned long long>(h.file_size), h.header_size);
  std::printf("sections  metadata @%llu +%llu, tensor table @%llu +%llu, data @%llu +%llu\n",
              static_cast<unsigned long long>(h.metadata_offset),
              static_cast<unsigned long long>(h.metadata_size),
              static_cast<unsigned long long>(h.table_offset), static_cast<unsigned long long>(h.table_size),
              static_cast<unsigned long long>(h.data_offset), static_cast<unsigned long long>(h.data_size));
  const auto with_crc = std::count_if(wf.tensors().begin(), wf.tensors().end(),
                                      [](const ssc::TensorInfo& t) { return t.has_crc32; });
  if (wf.checksums_verified()) {
    std::printf("checksums ok: tables (crc32 %08x) and %lld of %zu tensors that carry one\n", h.table_crc32,
                static_cast<long long>(with_crc), wf.tensors().size());
  } else {
    std::printf("checksums not verified (use --verify)\n");
  }

  std::size_t key_width = 3;
  for (const auto& e : wf.metadata().entries()) key_width = std::max(key_width, e.key.size());
  std::printf("\nmetadata  %zu entries\n", wf.metadata().size());
  for (const auto& e : wf.metadata().entries()) {
    std::printf("  %-*s  %-8s  %s\n", static_cast<int>(key_width), e.key.c_str(),
                std::string(to_string(e.value.type())).c_str(), e.value.to_display_string().c_str());
  }

  std::size_t name_width = 4;
  std::uint64_t total = 0;
  for (const auto& t : wf.tensors()) {
    name_width = std::max(name_width, t.name.size());
    total += t.byte_size;
  }
  std::printf("\ntensors   %zu, %llu bytes of data\n", wf.tensors().size(),
              static_cast<unsigned long long>(total));
  std::printf("  %-*s  %-5s  %-22s  %12s  %12s  %s\n", static_cast<int>(name_width), "name", "dtype", "shape",
              "offset", "bytes", "crc32");
  for (const auto& t : wf.tensors()) {
    char crc[16] = "-";
    if (t.has_crc32) std::snprintf(crc, sizeof crc, "%08x", t.crc32);
    std::printf("  %-*s  %-5s  %-22s  %12llu  %12llu  %s\n", static_cast<int>(name_width), t.name.c_str(),
                std::string(to_string(t.dtype)).c_str(), ssc::shape_to_string(t.shape).c_str(),
                static_cast<unsigned long long>(t.offset), static_cast<unsigned long long>(t.byte_size), crc);
  }
}

}  // namespace

void add_info_command(CLI::App& app) {
  auto args = std::make_shared<InfoArgs>();
  auto* cmd = app.add_subcommand("info", "Validate a weight file and print its header, metadata and tensors");
  cmd->add_option("weights", args->path, "The .hnw weight file")->required()->check(CLI::ExistingFile);
  cmd->add_flag("--verify", args->verify, "Also recompute the table and per-tensor CRC32s");
  cmd->callback([args] { run_info(*args); });
}

}  // namespace henav::cli
