// The LBSCNet graph (lbscnet-spec.md §1.2-§2.4) on henav::ssc ops. Dense tensors are all
// channel-blocked (Nc16hw / Nc16dhw) views into one arena; U-Net concatenations are zero-copy
// channel slices whenever they fall on 16-channel blocks (always for sem_base % 8 == 0), the
// producer then writes straight into the concat buffer. The completion branch's z-fold is a
// copy into PyTorch's channel order (c * D + z), so CCA and 1x1 weights are used unpermuted.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#if defined(HENAV_HAVE_OPENMP)
#include <omp.h>
#endif

#include "graph_lbscnet_impl.hpp"
#include "thread_id.hpp"
#include "henav/core/error.hpp"

namespace henav::ssc::detail {

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

using detail::thread_id;

Shape s2(int c, int h, int w) { return Shape{1, c, 1, h, w}; }
Shape s3(int c, int d, int h, int w) { return Shape{1, c, d, h, w}; }

bool slice_aligned(int c0, int count, int total) {
  return c0 % kChannelBlock == 0 && (count % kChannelBlock == 0 || c0 + count == total);
}

// Blocked 3-D [C, D, H, W] <-> blocked 2-D [C * D, H, W] with folded channel p = c * D + z.
void fold_copy(const TensorView& t3, const TensorView& t2, bool to2d, int threads) {
  const Shape s = t3.shape();
  const std::int64_t hw = std::int64_t{s.h} * s.w;
  const int pairs = s.c * s.d;
  // Pixel-major in chunks: the 16 (c, z) planes that share a 64-byte line are all copied while
  // the chunk's lines sit in L1/L2 (plane by plane, every line was fetched 16 times: 26 ms
  // for the 16 MiB of cca_1 at 128 x 128).
  constexpr std::int64_t kPixels = 64;
  const std::int64_t chunks = (hw + kPixels - 1) / kPixels;
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1)
  for (std::int64_t k = 0; k < chunks; ++k) {
    const std::int64_t i0 = k * kPixels, i1 = std::min(hw, i0 + kPixels);
    for (int p = 0; p < pairs; ++p) {
      const int c = p / s.d, z = p % s.d;
      float* a = t3.data() + t3.offset(0, c, z, 0, 0);
      float* b = t2.data() + t2.offset(0, p, 0, 0, 0);
      if (to2d)
        for (std::int64_t i = i0; i < i1; ++i) b[i * kChannelBlock] = a[i * kChannelBlock];
      else
        for (std::int64_t i = i0; i < i1; ++i) a[i * kChannelBlock] = b[i * kChannelBlock];
    }
  }
}

// Any-layout channel copy (2-D): dst channels [c0, c0 + C) = src channels [0, C); the path for
// concat slices that are not block aligned.
void copy_channels(const TensorView& src, const TensorView& dst, int c0, int threads) {
  const Shape s = src.shape();
  const std::int64_t hw = std::int64_t{s.h} * s.w;
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1)
  for (int c = 0; c < s.c; ++c) {
    const float* a = src.data() + src.offset(0, c, 0, 0, 0);
    float* b = dst.data() + dst.offset(0, c0 + c, 0, 0, 0);
    const std::int64_t sa = src.wstride(), sb = dst.wstride();
    for (std::int64_t i = 0; i < hw; ++i) b[i * sb] = a[i * sa];
  }
}

// Plain [C][H][W] -> blocked 2-D view (zeroes the padding lanes of its last block).
void plain_to_blocked(const float* src, const TensorView& dst, int threads) {
  const Shape s = dst.shape();
  const std::int64_t hw = std::int64_t{s.h} * s.w;
  const int cpad = round_up_channels(s.c);
#pragma omp parallel for schedule(static) num_threads(threads) if (threads > 1)
  for (int c = 0; c < cpad; ++c) {
    float* b = dst.data() + dst.offset(0, c, 0, 0, 0);
    if (c < s.c) {
      const float* a = src + c * hw;
      for (std::int64_t i = 0; i < hw; ++i) b[i * kChannelBlock] = a[i];
    } else {
      for (std::int64_t i = 0; i < hw; ++i) b[i * kChannelBlock] = 0.0f;
    }
  }
}

class Weights {
 public:
  explicit Weights(const WeightFile& f) : f_(f) {}
  std::vector<float> operator()(const std::string& name) const { return f_.to_f32(name); }
  float scalar(const std::string& name) const { return f_.to_f32(name).at(0); }

 private:
  const WeightFile& f_;
};

CrissCrossAttentionWeights cca_weights(const Weights& w, const std::string& p) {
  CrissCrossAttentionWeights c;
  c.query_weight = w(p + ".query_conv.weight");
  c.query_bias = w(p + ".query_conv.bias");
  c.key_weight = w(p + ".key_conv.weight");
  c.key_bias = w(p + ".key_conv.bias");
  c.value_weight = w(p + ".value_conv.weight");
  c.value_bias = w(p + ".value_conv.bias");
  c.gamma = w.scalar(p + ".gamma");
  return c;
}

Conv2d conv2d(const Weights& w, const std::string& p, int in, int out, int k, Activation act,
              ConvAlgorithm algo = ConvAlgorithm::Auto) {
  Conv2dParams cp;
  cp.in_channels = in;
  cp.out_channels = out;
  cp.kernel = k;
  cp.padding = k / 2;
  cp.activation = act;
  cp.algorithm = algo;
  return Conv2d::create(cp, w(p + ".weight"), w(p + ".bias"));
}

Conv3d conv3d(const Weights& w, const std::string& p, int in, int out, int pad, int dil) {
  Conv3dParams cp;
  cp.in_channels = in;
  cp.out_channels = out;
  cp.kernel = 3;
  cp.padding = pad;
  cp.dilation = dil;
  return Conv3d::create(cp, w(p + ".weight"), w(p + ".bias"));
}

}  // namespace

template <class F>
void LbscnetGraph::timed(const char* op, F&& f) {
  if (!opt.profile_ops) {
    f();
    return;
  }
  const auto t0 = Clock::now();
  f();
  prof.push_back({op, ms_since(t0)});
}

LbscnetGraph::LbscnetGraph(const WeightFile& file, const LbscnetOptions& options) : opt(options) {
  if (const Status s = options.validate(); !s)
    throw Error(ErrorCode::InvalidArgument, "LbscnetOptions: " + s.message(), "Lbscnet");
  cfg = LbscnetConfig::from_metadata(file.metadata());
  // Strict binding first: every tensor present with its shape, nothing extra. F16 / BF16 / F64
  // files are accepted and converted (the small committed test fixtures store f16).
  std::vector<TensorSpec> specs = lbscnet_tensor_specs(cfg);
  for (TensorSpec& s : specs)
    if (const TensorInfo* t = file.find(s.name))
      if (t->dtype == DType::F16 || t->dtype == DType::BF16 || t->dtype == DType::F64) s.dtype = t->dtype;
  file.bind(specs, BindMode::Strict);
  const Weights w(file);

  geo.dims = cfg.grid;
  geo.voxel_size = cfg.voxel_size;
  geo.origin = cfg.origin;
  const int X = cfg.grid[0], Y = cfg.grid[1], Z = cfg.grid[2], S = cfg.sem_base;
  const auto U = cfg.unet_channels();
  const auto K = cfg.cca_channels();
  const auto Cc = cfg.com_channels;

  // ---- sparse branch ----
  VoxelizeParams vp;
  const auto lim_max = cfg.lim_max();
  for (int a = 0; a < 3; ++a) {
    vp.lim_min[static_cast<std::size_t>(a)] = cfg.origin[static_cast<std::size_t>(a)];
    vp.lim_max[static_cast<std::size_t>(a)] = lim_max[static_cast<std::size_t>(a)];
    vp.size[static_cast<std::size_t>(a)] = cfg.grid[static_cast<std::size_t>(a)];
  }
  vp.crop_margin = cfg.crop_margin;
  vp.scales = {0.5f, 1.0f, 2.0f, 4.0f, 8.0f};
  voxelizer_.emplace(vp);
  std::vector<float> vw[14];
  const char* vn[7] = {"multi_scale_top_layers.5.linear", "multi_scale_top_layers.5.weight_linear",
                       "multi_scale_top_layers.1.linear", "multi_scale_top_layers.1.weight_linear",
                       "aggtopmeanproj", "aggtopproj", "aggfusion"};
  for (int t = 0; t < 7; ++t) {
    vw[2 * t] = w(std::string("preprocess.") + vn[t] + ".weight");
    vw[2 * t + 1] = w(std::string("preprocess.") + vn[t] + ".bias");
  }
  VfeWeights vf;
  LinearView* views[7] = {&vf.linear[0], &vf.weight_linear[0], &vf.linear[1], &vf.weight_linear[1],
                          &vf.mean_proj, &vf.proj, &vf.fusion};
  for (int t = 0; t < 7; ++t) *views[t] = LinearView{vw[2 * t].data(), vw[2 * t + 1].data()};
  vf.hidden = cfg.vfe_hidden;
  vf.out_channels = S;
  vfe_.emplace(vf, cfg.centre_voxel_size);

  for (int k = 1; k <= 3; ++k) {
    const int C = S << (k - 1);
    const std::string b = "sem_branch.conv" + std::to_string(k) + "_block.spconv_layers.0.";
    SubmConv3dParams p1;
    p1.in_channels = p1.out_channels = C;
    p1.kernel_size = 1;
    p1.has_bias = true;
    p1.spconv_kernel1_quirk = false;  // the file holds the effective matrix (henav.spconv_1x1_fixed)
    const auto w1 = w(b + "layers_in.0.weight"), b1 = w(b + "layers_in.0.bias");
    sfe_in_.emplace_back(p1, w1.data(), b1.data());
    SubmConv3dParams p3;
    p3.in_channels = p3.out_channels = C;
    p3.kernel_size = 3;
    p3.has_bias = true;
    p3.activation = SubmActivation::LeakyRelu;
    p3.negative_slope = 0.1f;
    const auto wa = w(b + "layers.0.weight"), ba = w(b + "layers.0.bias");
    sfe_a_.emplace_back(p3, wa.data(), ba.data());
    const auto wb = w(b + "layers.3.weight"), bb = w(b + "layers.3.bias");
    sfe_b_.emplace_back(p3, wb.data(), bb.data());

    const std::string p = "sem_branch.proj" + std::to_string(k) + "_block.";
    SgfeParams sp;
    sp.in_channels = sp.reduce_channels = C;
    sp.out_channels = 2 * C;
    sp.pool_scales = cfg.pool_scales;
    SgfeWeights sw;
    sw.reduce_w = w(p + "feature_reduce.weight");
    sw.reduce_b = w(p + "feature_reduce.bias");
    for (std::size_t i = 0; i < cfg.pool_scales.size(); ++i) {
      const std::string is = std::to_string(i);
      sw.ctx_w.push_back(w(p + "fc_list." + is + ".0.weight"));
      sw.ctx_b.push_back(w(p + "fc_list." + is + ".0.bias"));
      sw.gate_w.push_back(w(p + "fcs." + is + ".0.weight"));
      sw.gate_b.push_back(w(p + "fcs." + is + ".0.bias"));
    }
    sw.fc_w = w(p + "fc.0.weight");
    sw.out_fc_w = w(p + "out_fc.weight");
    sw.lin0_w = w(p + "linear_output.0.weight");
    sw.lin2_w = w(p + "linear_output.2.weight");
    sw.lin2_b = w(p + "linear_output.2.bias");
    sgfe_.push_back(Sgfe::create(sp, std::move(sw)));
  }
  for (int k = 0; k < 4; ++k) bevproj_.emplace_back(BevProjectionParams{k == 0 ? S : (S << (k - 1)) * 2});

  // ---- completion branch ----
  Conv3dBinaryInputParams ip;
  ip.out_channels = Cc[0];
  in_layer_ = Conv3dBinaryInput::create(ip, w("com_branch.in_layer.weight"), w("com_branch.in_layer.bias"));
  const std::string blocks[3] = {"com_branch.block_1.0.", "com_branch.block_2.1.", "com_branch.block_3.1."};
  const int cin[3] = {Cc[0], Cc[0], Cc[1]};
  for (int k = 0; k < 3; ++k) {
    const int pad = k == 2 ? 2 : 1, dil = k == 2 ? 2 : 1;
    red_[k] = conv3d(w, blocks[k] + "reduction", cin[k], Cc[static_cast<std::size_t>(k)], pad, dil);
    lay_[k] = conv3d(w, blocks[k] + "layer", Cc[static_cast<std::size_t>(k)], Cc[static_cast<std::size_t>(k)], pad, dil);
    add_relu_[k] = AddOp::create(Activation::relu());
    relu_ops_[k] = ActivationOp::create(Activation::relu());
    cca_[k] = CrissCrossAttention::create({K[static_cast<std::size_t>(k)]},
                                          cca_weights(w, "com_branch.criss_cross_attention_" + std::to_string(k + 1)));
  }
  for (auto& p : pool3_) p = MaxPoolOp::create({2, 2});
  red1a_ = conv2d(w, "com_branch.reduction_1.0", K[0], U[1], 1, Activation::relu());
  red1b_ = conv2d(w, "com_branch.reduction_1.2", U[1], U[1] / 2, 1, Activation::relu());
  red2_ = conv2d(w, "com_branch.reduction_2.0", K[1], U[2] / 2, 1, Activation::relu());

  // ---- BEV U-Net ----
  BatchNormParams bn;
  bn.gamma = w("bev_model.inc.conv.0.weight");
  bn.beta = w("bev_model.inc.conv.0.bias");
  bn.mean = w("bev_model.inc.conv.0.running_mean");
  bn.var = w("bev_model.inc.conv.0.running_var");
  bn.eps = cfg.bn_eps;
  inc_bn_ = BatchNormOp::create(bn);
  const std::string dcn[9] = {"bev_model.inc.conv.1.conv",     "bev_model.down1.mpconv.1.conv",
                              "bev_model.down2.mpconv.1.conv", "bev_model.down3.mpconv.1.conv",
                              "bev_model.down4.mpconv.1.conv", "bev_model.up1.conv.conv",
                              "bev_model.up2.conv.conv",       "bev_model.up3.conv.conv",
                              "bev_model.up4.conv.conv"};
  const int dci[9] = {Z + S, U[0], U[1], U[2], U[3], U[3] + U[4], U[2] + U[3], U[1] + U[2], U[0] + U[1]};
  const int dco[9] = {U[0], U[1], U[2], U[3], U[4], U[3], U[2], U[1], U[1]};
  const Activation leaky = Activation::leaky_relu(0.01f);
  // Encoder (inc, down1..4): Winograd F(2x2) (ConvAlgorithm::Auto). Decoder (up1..4, 51 of the
  // 92 GMAC), whose rounding error reaches only the logits: F(4x4), 1.5x faster still. F(4x4) in
  // the encoder breaks the full-grid parity tolerance of the x3f stage (docs/ssc/ops.md).
  for (int i = 0; i < 9; ++i) {
    const ConvAlgorithm algo = i >= 5 ? ConvAlgorithm::Winograd4x4 : ConvAlgorithm::Auto;
    dc_[i][0] = conv2d(w, dcn[i] + ".0", dci[i], dco[i], 3, leaky, algo);
    dc_[i][1] = conv2d(w, dcn[i] + ".3", dco[i], dco[i], 3, leaky, algo);
  }
  for (auto& p : pool2_) p = MaxPoolOp::create({2, 2});
  for (auto& u : up_) u = UpsampleBilinearOp::create({2});
  for (int j = 0; j < 3; ++j) {
    const std::string p = "bev_model.bev_fusions." + std::to_string(j) + ".";
    ScbFusionWeights fw;
    fw.sem_adapter_weight = w(p + "adapter_sem.weight");
    fw.sem_adapter_bias = w(p + "adapter_sem.bias");
    fw.com_adapter_weight = w(p + "adapter_com.weight");
    fw.com_adapter_bias = w(p + "adapter_com.bias");
    fw.bev_att_weight = w(p + "attention_bev.1.weight");
    fw.bev_att_bias = w(p + "attention_bev.1.bias");
    fw.sem_att_weight = w(p + "attention_sem.1.weight");
    fw.sem_att_bias = w(p + "attention_sem.1.bias");
    fw.com_att_weight = w(p + "attention_com.1.weight");
    fw.com_att_bias = w(p + "attention_com.1.bias");
    fw.cca = cca_weights(w, p + "criss_cross_attention");
    fusion_[j] = ScbFusion::create({U[static_cast<std::size_t>(j) + 1]}, std::move(fw));
  }
  HeadArgmaxParams hp;
  hp.in_channels = U[1];
  hp.classes = cfg.num_classes;
  hp.depth = Z;
  head_ = HeadArgmax::create(hp, w("bev_model.outc.conv.weight"), w("bev_model.outc.conv.bias"));
  if (opt.keep_stages) outc_ = conv2d(w, "bev_model.outc.conv", U[1], cfg.num_classes * Z, 1, Activation::none());

  labels.assign(geo.voxel_count(), 0);
  occ_in.assign(geo.voxel_count(), 0);
  if (opt.occupancy) occ_prob.assign(geo.voxel_count(), 0.0f);
  (void)X;
  (void)Y;
  prepare_dense();
}

void LbscnetGraph::prepare_dense() {
  const Context& ctx = opt.context;
  const int X = cfg.grid[0], Y = cfg.grid[1], Z = cfg.grid[2], S = cfg.sem_base;
  const auto U = cfg.unet_channels();
  const auto K = cfg.cca_channels();
  const auto Cc = cfg.com_channels;
  voxelizer_->prepare(ctx, opt.max_points);
  vfe_->prepare(ctx, opt.max_points);
  merged_.reserve(opt.max_points);  // voxels never outnumber points
  slab_.assign(static_cast<std::size_t>(std::max(1, ctx.threads)) * static_cast<std::size_t>(X) * static_cast<std::size_t>(Z), 0);
  prof.reserve(256);

  plan_ = ArenaPlan();
  struct Pending {
    ArenaPlan::BufferId id;
    Layout layout;
    Shape shape;
    TensorView* view;
  };
  std::vector<Pending> pend;
  auto T = [&](const char* name, TensorView& v, Layout l, Shape s) {
    pend.push_back({plan_.add_tensor(name, l, s), l, s, &v});
  };
  const Layout B3 = Layout::Nc16dhw, B2 = Layout::Nc16hw;
  // completion branch
  T("occ3d", occ3d_, Layout::Ncdhw, s3(1, Z, Y, X));
  const ArenaPlan::BufferId mask_id = plan_.add("binmask", in_layer_.workspace_bytes(s3(1, Z, Y, X)));
  int d = Z / 2, h = Y / 2, wd = X / 2;
  T("in_layer", cx_, B3, s3(Cc[0], d, h, wd));
  for (int k = 0; k < 3; ++k) {
    if (k > 0) {
      d /= 2, h /= 2, wd /= 2;
      T("pool3", p3_[k - 1], B3, s3(Cc[static_cast<std::size_t>(k) - 1], d, h, wd));
    }
    const int c = Cc[static_cast<std::size_t>(k)];
    T("res_a", a_[k], B3, s3(c, d, h, wd));
    T("res_t", t_[k], B3, s3(c, d, h, wd));
    T("res_o", o_[k], B3, s3(c, d, h, wd));
    T("fold", fold_[k], B2, s2(K[static_cast<std::size_t>(k)], h, wd));
  }
  T("red1a", r1a_, B2, s2(U[1], Y / 2, X / 2));
  T("bev_1", bev1_, B2, s2(U[1] / 2, Y / 2, X / 2));
  T("bev_2", bev2_, B2, s2(U[2] / 2, Y / 4, X / 4));
  // semantic BEV maps: plain from the projection, blocked for the U-Net
  T("bevplain0", bevplain_[0], Layout::Nchw, s2(S, Y, X));
  for (int k = 1; k <= 3; ++k) {
    T("bevplain", bevplain_[k], Layout::Nchw, s2((S << (k - 1)) * 2, Y >> k, X >> k));
    T("sem", sem_[k - 1], B2, s2((S << (k - 1)) * 2, Y >> k, X >> k));
  }
  // U-Net
  T("xin", xin_, B2, s2(Z + S, Y, X));
  T("inc_t", t0_, B2, s2(U[0], Y, X));
  const int catc[4] = {U[3] + U[4], U[2] + U[3], U[1] + U[2], U[0] + U[1]};
  const int skipc[4] = {U[3], U[2], U[1], U[0]};
  const int upc[4] = {U[4], U[3], U[2], U[1]};
  for (int j = 0; j < 4; ++j) T("cat", cat_[j], B2, s2(catc[j], Y >> (3 - j), X >> (3 - j)));
  // producers of unaligned slices write to buffers of their own
  TensorView own_skip[4], own_up[4];
  for (int j = 0; j < 4; ++j) {
    const int hh = Y >> (3 - j), ww = X >> (3 - j);
    if (!slice_aligned(0, skipc[j], catc[j])) T("skip_own", own_skip[j], B2, s2(skipc[j], hh, ww));
    if (!slice_aligned(skipc[j], upc[j], catc[j])) T("up_own", own_up[j], B2, s2(upc[j], hh, ww));
  }
  for (int k = 0; k < 4; ++k) {
    const int hh = Y >> (k + 1), ww = X >> (k + 1);
    T("down_pool", pool2out_[k], B2, s2(U[static_cast<std::size_t>(k)], hh, ww));
    T("down_t", td_[k], B2, s2(U[static_cast<std::size_t>(k) + 1], hh, ww));
    if (k < 3) T("down_d", d_[k], B2, s2(U[static_cast<std::size_t>(k) + 1], hh, ww));
  }
  T("x5", x5_, B2, s2(U[4], Y / 16, X / 16));
  const int yc[4] = {U[3], U[2], U[1], U[1]};
  for (int j = 0; j < 4; ++j) {
    const int hh = Y >> (3 - j), ww = X >> (3 - j);
    T("up_t", tu_[j], B2, s2(yc[j], hh, ww));
    T("up_y", y_[j], B2, s2(yc[j], hh, ww));
  }
  if (opt.keep_stages) T("logits", logits_, B2, s2(cfg.num_classes * Z, Y, X));
  arena.prepare(plan_);
  for (const Pending& p : pend) *p.view = arena.tensor(p.id, p.layout, p.shape);
  binmask_ = arena.buffer(mask_id);
  for (const Pending& p : pend) fill(*p.view, 0.0f);  // padding lanes and slices start at zero

  // placements: skip j of cat_[j] and the upsampled half
  Placed* skip_of[4] = {&xf_[2], &xf_[1], &xf_[0], &x1p_};
  for (int j = 0; j < 4; ++j) {
    Placed& s = *skip_of[j];
    s.cat = cat_[j];
    s.c0 = 0;
    s.needs_copy = !own_skip[j].empty();
    s.write = s.needs_copy ? own_skip[j] : cat_[j].channel_slice(0, skipc[j]);
    Placed& u = upp_[j];
    u.cat = cat_[j];
    u.c0 = skipc[j];
    u.needs_copy = !own_up[j].empty();
    u.write = u.needs_copy ? own_up[j] : cat_[j].channel_slice(skipc[j], upc[j]);
  }
  x1_ = x1p_.write;

  // bind the dense ops
  macs = 0;
  in_layer_.prepare(ctx, occ3d_, cx_, binmask_);
  macs += in_layer_.macs(occ3d_.shape());
  for (int k = 0; k < 3; ++k) {
    const TensorView& in = k == 0 ? cx_ : p3_[k - 1];
    if (k > 0) pool3_[k - 1].prepare(ctx, o_[k - 1], p3_[k - 1]);
    red_[k].prepare(ctx, in, a_[k]);
    relu_ops_[k].prepare(ctx, a_[k], t_[k]);
    lay_[k].prepare(ctx, t_[k], o_[k]);
    add_relu_[k].prepare(ctx, a_[k], o_[k], o_[k]);
    cca_[k].prepare(ctx, fold_[k], fold_[k]);
    macs += red_[k].macs(in.shape()) + lay_[k].macs(t_[k].shape()) + cca_[k].macs(fold_[k].shape());
  }
  red1a_.prepare(ctx, fold_[0], r1a_);
  red1b_.prepare(ctx, r1a_, bev1_);
  red2_.prepare(ctx, fold_[1], bev2_);
  macs += red1a_.macs(fold_[0].shape()) + red1b_.macs(r1a_.shape()) + red2_.macs(fold_[1].shape());

  inc_bn_.prepare(ctx, xin_, xin_);
  dc_[0][0].prepare(ctx, xin_, t0_);
  dc_[0][1].prepare(ctx, t0_, x1_);
  macs += dc_[0][0].macs(xin_.shape()) + dc_[0][1].macs(t0_.shape());
  const TensorView* com[3] = {&bev1_, &bev2_, &fold_[2]};
  for (int k = 0; k < 4; ++k) {
    const TensorView& prev = k == 0 ? x1_ : xf_[k - 1].write;
    pool2_[k].prepare(ctx, prev, pool2out_[k]);
    dc_[k + 1][0].prepare(ctx, pool2out_[k], td_[k]);
    const TensorView& dout = k < 3 ? d_[k] : x5_;
    dc_[k + 1][1].prepare(ctx, td_[k], dout);
    macs += dc_[k + 1][0].macs(pool2out_[k].shape()) + dc_[k + 1][1].macs(td_[k].shape());
    if (k < 3) {
      fusion_[k].prepare(ctx, d_[k], sem_[k], *com[k], xf_[k].write);
      macs += fusion_[k].macs(d_[k].shape());
    }
  }
  for (int j = 0; j < 4; ++j) {
    const TensorView& deep = j == 0 ? x5_ : y_[j - 1];
    up_[j].prepare(ctx, deep, upp_[j].write);
    dc_[5 + j][0].prepare(ctx, cat_[j], tu_[j]);
    dc_[5 + j][1].prepare(ctx, tu_[j], y_[j]);
    macs += dc_[5 + j][0].macs(cat_[j].shape()) + dc_[5 + j][1].macs(tu_[j].shape());
  }
  head_.prepare(ctx, y_[3], labels.data(), opt.occupancy ? occ_prob.data() : nullptr);
  macs += head_.macs(y_[3].shape());
  if (opt.keep_stages) outc_.prepare(ctx, y_[3], logits_);
}

void LbscnetGraph::keep_dense(const char* name, const TensorView& v) {
  if (!opt.keep_stages) return;
  LbscnetStage st;
  st.name = name;
  const Shape s = v.shape();
  st.shape = {s.c, s.d, s.h, s.w};
  st.data.resize(static_cast<std::size_t>(s.numel()));
  reorder(v, TensorView(st.data.data(), is_3d(v.layout()) ? Layout::Ncdhw : Layout::Nchw, s));
  stages.push_back(std::move(st));
}

void LbscnetGraph::keep_sparse(const char* name, const CoordSet& coords, const float* f, int channels) {
  if (!opt.keep_stages) return;
  LbscnetStage st;
  st.name = name;
  st.sparse = true;
  const auto n = static_cast<std::size_t>(coords.size());
  st.shape = {static_cast<int>(n), channels, 0, 0};
  st.data.assign(f, f + n * static_cast<std::size_t>(channels));
  st.coords.resize(n * 3);
  for (std::size_t r = 0; r < n; ++r) {
    const Coord& c = coords.coord(static_cast<std::int64_t>(r));
    st.coords[3 * r] = c.x;
    st.coords[3 * r + 1] = c.y;
    st.coords[3 * r + 2] = c.z;
  }
  stages.push_back(std::move(st));
}

void LbscnetGraph::run_sparse(const float* pts4, std::size_t n) {
  const Context& ctx = opt.context;
  const int S = cfg.sem_base;
  const auto t0 = Clock::now();
  const Voxelization* vxp = nullptr;
  timed("voxelize", [&] { vxp = &voxelizer_->run(pts4, n); });  // throws on NaN before anything changes
  const Voxelization& vx = *vxp;
  kept = vx.kept.size();
  const float scales[4] = {1.0f, 2.0f, 4.0f, 8.0f};
  int si[4];
  for (int k = 0; k < 4; ++k) si[k] = voxelizer_->scale_index(scales[k]);
  active = kept ? vx.scales[static_cast<std::size_t>(si[0])].voxels.size() : 0;
  // the dense occupancy input (when the caller gave none) is the scale-1 voxelisation
  if (kept == 0) {  // the original crashes here (spec §2.5.9); we run with empty semantic maps
    for (auto& c : coords_) c.reset();
    for (int k = 0; k < 4; ++k) fill(bevplain_[k], 0.0f);
    vox_ms_ = ms_since(t0);
    return;
  }
  timed("coordsets", [&] {
    for (int k = 0; k < 4; ++k) {
      const VoxelScale& vs = vx.scales[static_cast<std::size_t>(si[k])];
      coords_[k] = CoordSet::create(vs.extent, vs.voxels);
    }
  });
  const std::size_t m1 = static_cast<std::size_t>(coords_[0]->size());
  feat_[0].resize(m1 * static_cast<std::size_t>(S));
  timed("vfe", [&] { vfe_->run(pts4, vx, voxelizer_->params(), feat_[0].data()); });
  vox_ms_ = ms_since(t0);
  keep_sparse("vox_features", *coords_[0], feat_[0].data(), S);
  rulebooks_.clear();
  for (int b = 0; b < 3; ++b) {
    const int C = S << b;
    const auto& cs = coords_[b];
    const std::size_t m = static_cast<std::size_t>(cs->size()), mc = m * static_cast<std::size_t>(C);
    if (t1_.size() < mc) t1_.resize(mc);
    if (t2_.size() < mc) t2_.resize(mc);
    if (t3_.size() < mc) t3_.resize(mc);
    if (sgo_.size() < 2 * mc) sgo_.resize(2 * mc);
    const auto ub = static_cast<std::size_t>(b);
    timed("sfe.rulebook", [&] {
      sfe_in_[ub].prepare(ctx, rulebooks_, cs);
      sfe_a_[ub].prepare(ctx, rulebooks_, cs);
      sfe_b_[ub].prepare(ctx, rulebooks_, cs);
    });
    timed("sfe.subm", [&] {
      sfe_in_[ub].bind(feat_[b].data(), t1_.data());
      sfe_in_[ub].run();
      sfe_a_[ub].bind(feat_[b].data(), t2_.data());
      sfe_a_[ub].run();
      sfe_b_[ub].bind(t2_.data(), t3_.data(), t1_.data());
      sfe_b_[ub].run();
    });
    keep_sparse(b == 0 ? "sfe1" : b == 1 ? "sfe2" : "sfe3", *cs, t3_.data(), C);
    Sgfe& sg = sgfe_[static_cast<std::size_t>(b)];
    timed("sgfe", [&] {
      sg.prepare(ctx, cs);
      sg.bind(t3_.data(), sgo_.data());
      sg.run();
    });
    // downsample through the points: scatter-max of o over the next scale's voxels
    const VoxelScale& cur = vx.scales[static_cast<std::size_t>(si[b])];
    const VoxelScale& nxt = vx.scales[static_cast<std::size_t>(si[b + 1])];
    const std::size_t mn = static_cast<std::size_t>(coords_[b + 1]->size()), c2 = 2 * static_cast<std::size_t>(C);
    // (max is idempotent: a point whose (voxel, next voxel) pair was already merged adds
    // nothing, and the points of one voxel almost always share the next voxel, so this runs
    // about once per voxel instead of once per point)
    feat_[b + 1].assign(mn * c2, -std::numeric_limits<float>::infinity());
    merged_.assign(static_cast<std::size_t>(cs->size()), -1);
    for (std::size_t i = 0; i < kept; ++i) {
      const std::int32_t v = cur.point_voxel[i], w = nxt.point_voxel[i];
      std::int32_t& first = merged_[static_cast<std::size_t>(v)];
      if (first == w) continue;
      if (first < 0) first = w;
      const float* o = sgo_.data() + static_cast<std::size_t>(v) * c2;
      float* f = feat_[b + 1].data() + static_cast<std::size_t>(w) * c2;
      for (std::size_t c = 0; c < c2; ++c) f[c] = std::max(f[c], o[c]);
    }
    keep_sparse(b == 0 ? "sgfe1" : b == 1 ? "sgfe2" : "sgfe3", *coords_[b + 1], feat_[b + 1].data(),
                static_cast<int>(c2));
  }
  timed("bev_projection", [&] {
    for (int k = 0; k < 4; ++k) {
      BevProjection& bp = bevproj_[static_cast<std::size_t>(k)];
      bp.prepare(ctx, coords_[k]);
      bp.bind(feat_[k].data(), bevplain_[k].data());
      bp.run();
    }
  });
}

void LbscnetGraph::run_dense() {
  const int th = opt.context.threads;
  const int X = cfg.grid[0], Y = cfg.grid[1], Z = cfg.grid[2], S = cfg.sem_base;
  // occupancy: [x][y][z] bytes -> occ3d [z][y][x] floats and U-Net input channels 0..Z-1
  timed("inputs", [&] {
    float* o3 = occ3d_.data();
    const std::uint8_t* occ = occ_in.data();
    const std::int64_t cs = xin_.cstride();
    float* xi = xin_.data();
    // One y row at a time: its [x][z] columns are read once into a small slab, then written out
    // as contiguous x rows of every z plane (writing z-strided instead hits one cache set: the
    // planes are a multiple of 4 KiB apart).
#pragma omp parallel for schedule(static) num_threads(th) if (th > 1)
    for (int y = 0; y < Y; ++y) {
      std::uint8_t* slab = slab_.data() + static_cast<std::size_t>(thread_id()) * static_cast<std::size_t>(X * Z);
      for (int x = 0; x < X; ++x) {
        const std::uint8_t* col = occ + (static_cast<std::size_t>(x) * static_cast<std::size_t>(Y) + static_cast<std::size_t>(y)) * static_cast<std::size_t>(Z);
        float* px = xi + (static_cast<std::int64_t>(y) * X + x) * kChannelBlock;
        std::uint8_t* sx = slab + static_cast<std::size_t>(x) * static_cast<std::size_t>(Z);
        for (int z = 0; z < Z; ++z) {
          sx[z] = col[z];
          px[(z / kChannelBlock) * cs + z % kChannelBlock] = col[z] ? 1.0f : 0.0f;
        }
      }
      for (int z = 0; z < Z; ++z) {
        float* row = o3 + (static_cast<std::int64_t>(z) * Y + y) * X;
        for (int x = 0; x < X; ++x) row[x] = slab[static_cast<std::size_t>(x) * static_cast<std::size_t>(Z) + static_cast<std::size_t>(z)] ? 1.0f : 0.0f;
      }
    }
    plain_to_blocked(bevplain_[0].data(), xin_.channel_slice(Z, S), th);
    for (int k = 1; k <= 3; ++k) plain_to_blocked(bevplain_[k].data(), sem_[k - 1], th);
  });
  if (opt.keep_stages) {
    keep_dense("bev_dense", xin_.channel_slice(Z, S));
    for (int k = 0; k < 3; ++k) keep_dense(k == 0 ? "proj1_bev" : k == 1 ? "proj2_bev" : "proj3_bev", sem_[k]);
  }
  // completion branch
  timed("in_layer", [&] { in_layer_.run(); });
  static const char* const kRes[3] = {"res1", "res2", "res3"};
  for (int k = 0; k < 3; ++k) {
    if (k > 0) timed("maxpool3d", [&] { pool3_[k - 1].run(); });
    timed("resblock.reduction", [&] { red_[k].run(); });
    timed("resblock.relu", [&] { relu_ops_[k].run(); });
    timed("resblock.layer", [&] { lay_[k].run(); });
    timed("resblock.add_relu", [&] { add_relu_[k].run(); });
    timed("zfold", [&] { fold_copy(o_[k], fold_[k], true, th); });
    timed(k == 0 ? "cca_1" : k == 1 ? "cca_2" : "cca_3", [&] { cca_[k].run(); });
    if (k < 2 || opt.keep_stages) timed("zunfold", [&] { fold_copy(o_[k], fold_[k], false, th); });
    keep_dense(kRes[k], o_[k]);
  }
  timed("reductions", [&] {
    red1a_.run();
    red1b_.run();
    red2_.run();
  });
  keep_dense("bev_1", bev1_);
  keep_dense("bev_2", bev2_);
  keep_dense("bev_3", fold_[2]);
  // U-Net
  timed("inc.bn", [&] { inc_bn_.run(); });
  timed("inc.conv0", [&] { dc_[0][0].run(); });
  timed("inc.conv1", [&] { dc_[0][1].run(); });
  keep_dense("x1", x1_);
  static const char* const kXf[3] = {"x2f", "x3f", "x4f"};
  for (int k = 0; k < 4; ++k) {
    static const char* const kDn[4][3] = {{"down1.pool", "down1.conv0", "down1.conv1"}, {"down2.pool", "down2.conv0", "down2.conv1"},
                                          {"down3.pool", "down3.conv0", "down3.conv1"}, {"down4.pool", "down4.conv0", "down4.conv1"}};
    timed(kDn[k][0], [&] { pool2_[k].run(); });
    timed(kDn[k][1], [&] { dc_[k + 1][0].run(); });
    timed(kDn[k][2], [&] { dc_[k + 1][1].run(); });
    if (k < 3) {
      timed(k == 0 ? "fusion0" : k == 1 ? "fusion1" : "fusion2", [&] { fusion_[k].run(); });
      keep_dense(kXf[k], xf_[k].write);
    }
  }
  keep_dense("x5", x5_);
  if (x1p_.needs_copy) copy_channels(x1p_.write, x1p_.cat, 0, th);
  for (int k = 0; k < 3; ++k)
    if (xf_[k].needs_copy) copy_channels(xf_[k].write, xf_[k].cat, 0, th);
  for (int j = 0; j < 4; ++j) {
    static const char* const kUp[4][3] = {{"up1.upsample", "up1.conv0", "up1.conv1"}, {"up2.upsample", "up2.conv0", "up2.conv1"},
                                          {"up3.upsample", "up3.conv0", "up3.conv1"}, {"up4.upsample", "up4.conv0", "up4.conv1"}};
    timed(kUp[j][0], [&] {
      up_[j].run();
      if (upp_[j].needs_copy) copy_channels(upp_[j].write, upp_[j].cat, upp_[j].c0, th);
    });
    timed(kUp[j][1], [&] { dc_[5 + j][0].run(); });
    timed(kUp[j][2], [&] { dc_[5 + j][1].run(); });
  }
}

void LbscnetGraph::run(const float* points, std::size_t n, int stride, const std::uint8_t* occupancy) {
  if (points == nullptr && n > 0) throw Error(ErrorCode::InvalidArgument, "points is null", "Lbscnet::run_points");
  if (stride < 3 || stride > 64)
    throw Error(ErrorCode::InvalidArgument, "stride must be in [3, 64], got " + std::to_string(stride),
                "Lbscnet::run_points");
  const auto t0 = Clock::now();
  stages.clear();
  prof.clear();
  const float* pts4 = points;
  if (stride != 4) {  // the sparse ops read (x, y, z, r) rows
    if (pts_.size() < 4 * n) pts_.resize(4 * n);
    for (std::size_t i = 0; i < n; ++i) {
      const float* p = points + i * static_cast<std::size_t>(stride);
      float* q = pts_.data() + 4 * i;
      q[0] = p[0];
      q[1] = p[1];
      q[2] = p[2];
      q[3] = stride >= 4 ? p[3] : std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]) / 10.0f;
    }
    pts4 = pts_.data();
  }
  run_sparse(pts4, n);
  if (occupancy) {
    for (std::size_t i = 0; i < occ_in.size(); ++i) occ_in[i] = occupancy[i] ? 1 : 0;
  } else {
    std::fill(occ_in.begin(), occ_in.end(), std::uint8_t{0});
    if (coords_[0])
      for (const Coord& c : coords_[0]->coords()) occ_in[geo.index(c.x, c.y, c.z)] = 1;
  }
  timings.voxelize_ms = vox_ms_;
  const auto t1 = Clock::now();
  const double sparse_ms = std::chrono::duration<double, std::milli>(t1 - t0).count() - vox_ms_;
  run_dense();
  const auto t2 = Clock::now();
  timed("head", [&] { head_.run(); });
  if (opt.keep_stages) {
    keep_dense("x_up4", y_[3]);
    outc_.run();
    keep_dense("logits", logits_);
  }
  const auto t3 = Clock::now();
  timings.network_ms = sparse_ms + std::chrono::duration<double, std::milli>(t2 - t1).count();
  timings.head_ms = std::chrono::duration<double, std::milli>(t3 - t2).count();
  timings.total_ms = std::chrono::duration<double, std::milli>(t3 - t0).count();
}

void LbscnetGraph::run_voxels(const std::uint8_t* occupancy) {
  if (occupancy == nullptr) throw Error(ErrorCode::InvalidArgument, "occupancy is null", "Lbscnet::run_voxels");
  std::size_t m = 0;
  for (std::size_t i = 0; i < occ_in.size(); ++i) m += occupancy[i] ? 1 : 0;
  std::vector<float>& pts = voxel_cloud_;
  if (pts.size() < 4 * m) pts.resize(4 * m);
  std::size_t k = 0;
  for (int x = 0; x < geo.dims[0]; ++x)
    for (int y = 0; y < geo.dims[1]; ++y)
      for (int z = 0; z < geo.dims[2]; ++z)
        if (occupancy[geo.index(x, y, z)]) {
          const auto c = geo.centre(x, y, z);
          float* q = pts.data() + 4 * k++;
          q[0] = c[0];
          q[1] = c[1];
          q[2] = c[2];
          q[3] = std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]) / 10.0f;
        }
  run(pts.data(), m, 4, occupancy);
}

}  // namespace henav::ssc::detail
