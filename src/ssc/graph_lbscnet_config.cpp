// LbscnetConfig (from weight-file metadata) and the list of tensors the graph binds.
#include <cmath>
#include <string>

#include "henav/core/error.hpp"
#include "graph_lbscnet_impl.hpp"

namespace henav::ssc {

namespace {

[[noreturn]] void parse_error(const std::string& key, const std::string& what) {
  throw Error(ErrorCode::ParseError, "metadata key '" + key + "' " + what, "LbscnetConfig::from_metadata");
}

const MetaValue& require(const Metadata& m, const std::string& key) {
  const MetaValue* v = m.find(key);
  if (!v) parse_error(key, "is missing");
  return *v;
}

template <class F>
auto typed(const std::string& key, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const Error& e) {
    parse_error(key, std::string("has the wrong type: ") + e.what());
  }
}

int as_int(const Metadata& m, const std::string& key) {
  const std::uint64_t v = typed(key, [&] { return require(m, key).as_u64(); });
  if (v > 1u << 20) parse_error(key, "is out of range: " + std::to_string(v));
  return static_cast<int>(v);
}

std::vector<double> f64s(const Metadata& m, const std::string& key, std::size_t n) {
  const auto& v = typed(key, [&]() -> const std::vector<double>& { return require(m, key).as_f64_array(); });
  if (n && v.size() != n) parse_error(key, "has " + std::to_string(v.size()) + " values, expected " + std::to_string(n));
  return v;
}

std::vector<std::uint64_t> u64s(const Metadata& m, const std::string& key, std::size_t n) {
  const auto& v = typed(key, [&]() -> const std::vector<std::uint64_t>& { return require(m, key).as_u64_array(); });
  if (n && v.size() != n) parse_error(key, "has " + std::to_string(v.size()) + " values, expected " + std::to_string(n));
  for (auto x : v)
    if (x > 1u << 20) parse_error(key, "has an out-of-range value " + std::to_string(x));
  return v;
}

}  // namespace

std::array<float, 3> LbscnetConfig::lim_max() const noexcept {
  // Same rule as tools/lbscnet/configs.py: float(m + n * voxel) computed in double.
  std::array<float, 3> r{};
  for (int a = 0; a < 3; ++a)
    r[static_cast<std::size_t>(a)] = static_cast<float>(static_cast<double>(origin[static_cast<std::size_t>(a)]) +
                                                        grid[static_cast<std::size_t>(a)] *
                                                            static_cast<double>(voxel_size[static_cast<std::size_t>(a)]));
  return r;
}

std::array<int, 5> LbscnetConfig::unet_channels() const noexcept {
  const int s = sem_base;
  return {2 * s, 4 * s, 8 * s, 16 * s, 16 * s};
}

std::array<int, 3> LbscnetConfig::cca_channels() const noexcept {
  const int z = grid[2];
  return {com_channels[0] * z / 2, com_channels[1] * z / 4, com_channels[2] * z / 8};
}

Status LbscnetConfig::validate() const {
  const int x = grid[0], y = grid[1], z = grid[2];
  if (x < 16 || y < 16 || x > 4096 || y > 4096 || x % 16 || y % 16)
    return Status::failure("grid x, y must be multiples of 16 in [16, 4096] (4 U-Net poolings), got " +
                           std::to_string(x) + ", " + std::to_string(y));
  if (z < 16 || z > 512 || z % 16)
    return Status::failure("grid z must be a multiple of 16 in [16, 512] (stride-2 in_layer, 2 poolings, and the "
                           "U-Net input's occupancy channels), got " + std::to_string(z));
  for (float v : voxel_size)
    if (!(v > 0.0f) || v > 100.0f) return Status::failure("voxel_size must be in (0, 100] m");
  for (float o : origin)
    if (!std::isfinite(o)) return Status::failure("origin must be finite");
  if (num_classes < 2 || num_classes > 256) return Status::failure("num_classes must be in [2, 256]");
  if (!class_names.empty() && static_cast<int>(class_names.size()) != num_classes)
    return Status::failure("class_names has " + std::to_string(class_names.size()) + " names for " +
                           std::to_string(num_classes) + " classes");
  if (sem_base < 2 || sem_base > 256 || sem_base % 2) return Status::failure("sem_base must be even and in [2, 256]");
  for (int c : com_channels)
    if (c < 1 || c > 1024) return Status::failure("com_channels must be in [1, 1024]");
  if (vfe_hidden < 1 || vfe_hidden > 1024) return Status::failure("vfe_hidden must be in [1, 1024]");
  const auto u = unet_channels();
  const auto k = cca_channels();
  if (k[2] != u[3] / 2)
    return Status::failure("bev_3 = res3 folded has " + std::to_string(k[2]) + " channels (com_channels[2] * z / 8), "
                           "fusion2 needs unet[3] / 2 = " + std::to_string(u[3] / 2));
  if (!(centre_voxel_size > 0.0f)) return Status::failure("centre_voxel_size must be > 0");
  if (!(crop_margin >= 0.0f) || crop_margin > 0.5f) return Status::failure("crop_margin must be in [0, 0.5]");
  if (pool_scales.empty() || pool_scales.size() > 8) return Status::failure("pool_scales needs 1..8 entries");
  for (int p : pool_scales)
    if (p < 1 || p > 64) return Status::failure("pool_scales entries must be in [1, 64]");
  if (!(bn_eps > 0.0f)) return Status::failure("bn_eps must be > 0");
  return Status::ok();
}

LbscnetConfig LbscnetConfig::from_metadata(const Metadata& m) {
  const ModelInfo info = read_model_info(m);  // ParseError naming the key
  if (info.arch != "lbscnet" || info.arch_version != 1)
    throw Error(ErrorCode::Unsupported, "architecture '" + info.arch + "' v" + std::to_string(info.arch_version) +
                                            " is not lbscnet v1", "LbscnetConfig::from_metadata");
  if (info.input_layout != "xyzr")
    throw Error(ErrorCode::Unsupported, "input layout '" + info.input_layout + "' is not xyzr",
                "LbscnetConfig::from_metadata");
  if (!info.has_grid_origin) parse_error(std::string(meta_keys::kGridOrigin), "is missing (the grid's frame)");
  LbscnetConfig c;
  const MetaValue* name = m.find("lbscnet.config");
  c.name = name ? typed("lbscnet.config", [&] { return name->as_string(); }) : std::string("lbscnet");
  if (const MetaValue* f = m.find("lbscnet.frame")) c.frame = typed("lbscnet.frame", [&] { return f->as_string(); });
  for (int a = 0; a < 3; ++a) {
    const auto i = static_cast<std::size_t>(a);
    if (info.grid_dims[i] > 4096) parse_error(std::string(meta_keys::kGridDims), "is out of range");
    c.grid[i] = static_cast<int>(info.grid_dims[i]);
    c.voxel_size[i] = static_cast<float>(info.voxel_size[i]);
    c.origin[i] = static_cast<float>(info.grid_origin[i]);
  }
  if (info.num_classes > 256) parse_error(std::string(meta_keys::kNumClasses), "is out of range");
  c.num_classes = static_cast<int>(info.num_classes);
  if (const MetaValue* cn = m.find(meta_keys::kClassNames))
    c.class_names = typed(std::string(meta_keys::kClassNames), [&] { return cn->as_string_array(); });
  c.sem_base = as_int(m, "lbscnet.sem_base");
  const auto cc = u64s(m, "lbscnet.com_channels", 3);
  for (int a = 0; a < 3; ++a) c.com_channels[static_cast<std::size_t>(a)] = static_cast<int>(cc[static_cast<std::size_t>(a)]);
  c.vfe_hidden = as_int(m, "lbscnet.vfe_hidden");
  c.centre_voxel_size = static_cast<float>(typed("lbscnet.centre_voxel_size",
                                                 [&] { return require(m, "lbscnet.centre_voxel_size").as_f64(); }));
  c.crop_margin = static_cast<float>(typed("lbscnet.crop_margin", [&] { return require(m, "lbscnet.crop_margin").as_f64(); }));
  const auto ps = u64s(m, "lbscnet.pool_scales", 0);
  c.pool_scales.assign(ps.begin(), ps.end());
  c.bn_eps = static_cast<float>(typed("lbscnet.bn_eps", [&] { return require(m, "lbscnet.bn_eps").as_f64(); }));
  const auto pts = f64s(m, "lbscnet.point_scales", 0);
  if (pts != std::vector<double>{0.5, 1.0}) parse_error("lbscnet.point_scales", "must be [0.5, 1.0] (the graph's VFE)");
  // Redundant keys must agree with what they are derived from: a hand-edited file is caught.
  const auto sc = u64s(m, "lbscnet.sem_channels", 3);
  const auto uc = u64s(m, "lbscnet.unet_channels", 5);
  const auto u = c.unet_channels();
  for (int a = 0; a < 3; ++a)
    if (sc[static_cast<std::size_t>(a)] != static_cast<std::uint64_t>(c.sem_base << a))
      parse_error("lbscnet.sem_channels", "disagrees with lbscnet.sem_base");
  for (int a = 0; a < 5; ++a)
    if (uc[static_cast<std::size_t>(a)] != static_cast<std::uint64_t>(u[static_cast<std::size_t>(a)]))
      parse_error("lbscnet.unet_channels", "disagrees with lbscnet.sem_base");
  if (const MetaValue* f = m.find(meta_keys::kBnFolded))
    if (typed(std::string(meta_keys::kBnFolded), [&] { return f->as_u64(); }) != 1)
      throw Error(ErrorCode::Unsupported, "the graph needs BatchNorm-folded weights (henav.bn_folded = 1)",
                  "LbscnetConfig::from_metadata");
  const MetaValue* fixed = m.find(meta_keys::kSpconv1x1Fixed);
  if (!fixed || typed(std::string(meta_keys::kSpconv1x1Fixed), [&] { return fixed->as_u64(); }) != 1)
    throw Error(ErrorCode::Unsupported, "the graph needs henav.spconv_1x1_fixed = 1 (effective 1x1 matrices)",
                "LbscnetConfig::from_metadata");
  if (const Status s = c.validate(); !s)
    throw Error(ErrorCode::InvalidArgument, "inconsistent LBSCNet configuration: " + s.message(),
                "LbscnetConfig::from_metadata");
  return c;
}

Status LbscnetOptions::validate() const {
  if (context.threads < 1 || context.threads > 256) return Status::failure("context.threads must be in [1, 256]");
  if (!labels && !occupancy && !keep_stages) return Status::failure("labels, occupancy or keep_stages must be set");
  if (max_points > (std::size_t{1} << 28)) return Status::failure("max_points must be <= 2^28");
  return Status::ok();
}

namespace detail {

std::vector<TensorSpec> lbscnet_tensor_specs(const LbscnetConfig& c) {
  std::vector<TensorSpec> s;
  auto add = [&](std::string name, std::vector<std::uint64_t> shape) {
    s.push_back(TensorSpec{std::move(name), DType::F32, std::move(shape)});
  };
  using U = std::uint64_t;
  const U H = static_cast<U>(c.vfe_hidden), S = static_cast<U>(c.sem_base), Z = static_cast<U>(c.grid[2]);
  for (const char* k : {"5", "1"}) {
    const std::string p = std::string("preprocess.multi_scale_top_layers.") + k;
    add(p + ".linear.weight", {H, 10});
    add(p + ".linear.bias", {H});
    add(p + ".weight_linear.weight", {H, 6});
    add(p + ".weight_linear.bias", {H});
  }
  add("preprocess.aggtopmeanproj.weight", {S, 6});
  add("preprocess.aggtopmeanproj.bias", {S});
  add("preprocess.aggtopproj.weight", {S, 4 * H});
  add("preprocess.aggtopproj.bias", {S});
  add("preprocess.aggfusion.weight", {S, S});
  add("preprocess.aggfusion.bias", {S});
  for (int k = 1; k <= 3; ++k) {
    const U C = S << (k - 1), h = C / 2;
    const std::string b = "sem_branch.conv" + std::to_string(k) + "_block.spconv_layers.0.";
    add(b + "layers_in.0.weight", {C, C});
    add(b + "layers_in.0.bias", {C});
    for (const char* l : {"layers.0", "layers.3"}) {
      add(b + l + ".weight", {C, 3, 3, 3, C});
      add(b + l + ".bias", {C});
    }
    const std::string p = "sem_branch.proj" + std::to_string(k) + "_block.";
    add(p + "feature_reduce.weight", {C, C});
    add(p + "feature_reduce.bias", {C});
    for (std::size_t i = 0; i < c.pool_scales.size(); ++i) {
      const std::string is = std::to_string(i);
      add(p + "fc_list." + is + ".0.weight", {h, C});
      add(p + "fc_list." + is + ".0.bias", {h});
      add(p + "fcs." + is + ".0.weight", {h, h});
      add(p + "fcs." + is + ".0.bias", {h});
    }
    add(p + "fc.0.weight", {h, h});
    add(p + "out_fc.weight", {C, h});
    add(p + "linear_output.0.weight", {C, 2 * C});
    add(p + "linear_output.2.weight", {2 * C, C});
    add(p + "linear_output.2.bias", {2 * C});
  }
  const U c1 = static_cast<U>(c.com_channels[0]), c2 = static_cast<U>(c.com_channels[1]),
          c3 = static_cast<U>(c.com_channels[2]);
  add("com_branch.in_layer.weight", {c1, 1, 7, 7, 7});
  add("com_branch.in_layer.bias", {c1});
  const std::string blocks[3] = {"com_branch.block_1.0.", "com_branch.block_2.1.", "com_branch.block_3.1."};
  const U cin[3] = {c1, c1, c2}, cout[3] = {c1, c2, c3};
  for (int k = 0; k < 3; ++k) {
    add(blocks[k] + "reduction.weight", {cout[k], cin[k], 3, 3, 3});
    add(blocks[k] + "reduction.bias", {cout[k]});
    add(blocks[k] + "layer.weight", {cout[k], cout[k], 3, 3, 3});
    add(blocks[k] + "layer.bias", {cout[k]});
  }
  auto cca = [&](const std::string& p, U C) {
    add(p + ".gamma", {1});
    for (const char* q : {".query_conv", ".key_conv", ".value_conv"}) {
      add(p + q + ".weight", {C, C, 1, 1});
      add(p + q + ".bias", {C});
    }
  };
  const auto kc = c.cca_channels();
  for (int k = 0; k < 3; ++k)
    cca("com_branch.criss_cross_attention_" + std::to_string(k + 1), static_cast<U>(kc[static_cast<std::size_t>(k)]));
  const auto uu = c.unet_channels();
  const U u0 = static_cast<U>(uu[0]), u1 = static_cast<U>(uu[1]), u2 = static_cast<U>(uu[2]), u3 = static_cast<U>(uu[3]),
          u4 = static_cast<U>(uu[4]);
  add("com_branch.reduction_1.0.weight", {u1, static_cast<U>(kc[0]), 1, 1});
  add("com_branch.reduction_1.0.bias", {u1});
  add("com_branch.reduction_1.2.weight", {u1 / 2, u1, 1, 1});
  add("com_branch.reduction_1.2.bias", {u1 / 2});
  add("com_branch.reduction_2.0.weight", {u2 / 2, static_cast<U>(kc[1]), 1, 1});
  add("com_branch.reduction_2.0.bias", {u2 / 2});
  for (const char* t : {"weight", "bias", "running_mean", "running_var"})
    add(std::string("bev_model.inc.conv.0.") + t, {Z + S});
  auto dc = [&](const std::string& p, U in, U out) {
    add(p + ".0.weight", {out, in, 3, 3});
    add(p + ".0.bias", {out});
    add(p + ".3.weight", {out, out, 3, 3});
    add(p + ".3.bias", {out});
  };
  dc("bev_model.inc.conv.1.conv", Z + S, u0);
  dc("bev_model.down1.mpconv.1.conv", u0, u1);
  dc("bev_model.down2.mpconv.1.conv", u1, u2);
  dc("bev_model.down3.mpconv.1.conv", u2, u3);
  dc("bev_model.down4.mpconv.1.conv", u3, u4);
  dc("bev_model.up1.conv.conv", u3 + u4, u3);
  dc("bev_model.up2.conv.conv", u2 + u3, u2);
  dc("bev_model.up3.conv.conv", u1 + u2, u1);
  dc("bev_model.up4.conv.conv", u0 + u1, u1);
  add("bev_model.outc.conv.weight", {static_cast<U>(c.num_classes) * Z, u1, 1, 1});
  add("bev_model.outc.conv.bias", {static_cast<U>(c.num_classes) * Z});
  const U fc[3] = {u1, u2, u3};
  for (int j = 0; j < 3; ++j) {
    const std::string p = "bev_model.bev_fusions." + std::to_string(j) + ".";
    const U C = fc[j];
    for (const char* a : {"attention_bev", "attention_sem", "attention_com"}) {
      add(p + a + ".1.weight", {C, C, 1, 1});
      add(p + a + ".1.bias", {C});
    }
    for (const char* a : {"adapter_sem", "adapter_com"}) {
      add(p + a + ".weight", {C, C / 2, 1, 1});
      add(p + a + ".bias", {C});
    }
    cca(p + "criss_cross_attention", C);
  }
  return s;
}

}  // namespace detail
}  // namespace henav::ssc
