// `henav dataset`: scene-completion training data from seeded worlds in SemanticKITTI's layout
// (sim::write_ssc_dataset; docs/dataset.md).
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "henav/sim/ssc_dataset.hpp"

namespace henav::cli {
namespace {

struct DatasetArgs {
  std::string out;
  std::vector<std::string> worlds{"room", "corridor", "forest"};
  std::uint64_t first_seed = 1000;
  int worlds_per_kind = 4;
  int frames = 16;
  int val_every = 4;
  double noise = 0.0;
  int ray_stride = 2;
};

void run_dataset(const DatasetArgs& a) {
  sim::SscDatasetOptions o;
  o.kinds.clear();
  for (const std::string& w : a.worlds) o.kinds.push_back(world_kind(w));
  o.first_seed = a.first_seed;
  o.worlds_per_kind = a.worlds_per_kind;
  o.frames_per_world = a.frames;
  o.val_every = a.val_every;
  o.camera.noise_stddev = a.noise;
  o.ray_stride = a.ray_stride;
  const sim::SscDatasetSummary s = sim::write_ssc_dataset(a.out, o, [](int done, int total) {
    std::fprintf(stderr, "dataset: %d/%d sequences\n", done, total);
  });
  std::printf("wrote %d sequences (%d train, %d val), %d frames to %s\n", s.sequences, s.train_sequences,
              s.val_sequences, s.frames, a.out.c_str());
  std::printf("occupied %.2f %% of valid voxels, invalid %.2f %% of all voxels\n", 100.0 * s.occupied_fraction,
              100.0 * s.invalid_fraction);
}

}  // namespace

void add_dataset_command(CLI::App& app) {
  auto args = std::make_shared<DatasetArgs>();
  auto* cmd = app.add_subcommand("dataset", "Write scene-completion training data from seeded worlds "
                                            "(SemanticKITTI layout, robot-local grid)");
  cmd->add_option("--out", args->out, "Output directory (created)")->required();
  cmd->add_option("--world", args->worlds, "World kinds (comma list)")->delimiter(',')
      ->check(CLI::IsMember(world_names()))->capture_default_str();
  cmd->add_option("--first-seed", args->first_seed, "First world seed of each kind")->capture_default_str();
  cmd->add_option("--worlds", args->worlds_per_kind, "Worlds (sequences) per kind")->check(CLI::Range(1, 10000))
      ->capture_default_str();
  cmd->add_option("--frames", args->frames, "Frames per world, along its proven path")->check(CLI::Range(1, 10000))
      ->capture_default_str();
  cmd->add_option("--val-every", args->val_every, "Every N-th sequence is validation (0: none)")
      ->check(CLI::Range(0, 10000))->capture_default_str();
  cmd->add_option("--noise", args->noise, "Depth noise stddev per metre")->check(CLI::Range(0.0, 0.5))
      ->capture_default_str();
  cmd->add_option("--ray-stride", args->ray_stride, "Pixels between visibility rays")->check(CLI::Range(1, 32))
      ->capture_default_str();
  cmd->callback([args] { run_dataset(*args); });
}

}  // namespace henav::cli
