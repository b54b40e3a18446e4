#include "henav/ssc/tensor.hpp"

#include <algorithm>
#include <sstream>

#include "henav/core/error.hpp"

namespace henav::ssc {

const char* to_string(Layout layout) noexcept {
  switch (layout) {
    case Layout::Nchw: return "NCHW";
    case Layout::Ncdhw: return "NCDHW";
    case Layout::Nc16hw: return "NC16HW";
    case Layout::Nc16dhw: return "NC16DHW";
  }
  return "?";
}

std::string to_string(const Shape& s) {
  std::ostringstream os;
  os << '[' << s.n << ", " << s.c << ", " << s.d << ", " << s.h << ", " << s.w << ']';
  return os.str();
}

std::int64_t storage_floats(Layout layout, const Shape& s) noexcept {
  const std::int64_t c = is_blocked(layout) ? round_up_channels(s.c) : s.c;
  return std::int64_t{s.n} * c * s.spatial();
}

TensorView::TensorView(float* data, Layout layout, Shape shape) noexcept
    : data_(data), layout_(layout), shape_(shape) {
  if (!is_3d(layout)) shape_.d = 1;
  const std::int64_t plane = shape_.spatial() * wstride();  // one channel or one block
  cstride_ = plane;
  nstride_ = plane * channel_blocks();
}

bool TensorView::is_contiguous() const noexcept {
  const std::int64_t plane = shape_.spatial() * wstride();
  return cstride_ == plane && (shape_.n == 1 || nstride_ == plane * channel_blocks());
}

TensorView TensorView::channel_slice(int c0, int count) const {
  const bool ok_range = c0 >= 0 && count > 0 && c0 + count <= shape_.c;
  const bool ok_block = !is_blocked(layout_) ||
                        (c0 % kChannelBlock == 0 &&
                         (c0 + count == shape_.c || count % kChannelBlock == 0));
  if (!ok_range || !ok_block) {
    std::ostringstream os;
    os << "channel_slice(" << c0 << ", " << count << ") of a " << to_string(layout_)
       << " tensor of shape " << to_string(shape_)
       << (ok_range ? " must start and end on a 16-channel block" : " is out of range");
    throw Error(ErrorCode::InvalidArgument, os.str(), "TensorView");
  }
  TensorView v = *this;
  const int cb = is_blocked(layout_) ? kChannelBlock : 1;
  v.data_ = data_ + (c0 / cb) * cstride_;
  v.shape_.c = count;
  return v;
}

namespace {
[[noreturn]] void not_foldable(const TensorView& v, const char* why) {
  std::ostringstream os;
  os << "cannot fold a " << to_string(v.layout()) << " tensor of shape " << to_string(v.shape())
     << ": " << why;
  throw Error(ErrorCode::InvalidArgument, os.str(), "fold_depth_into_channels");
}
}  // namespace

TensorView fold_depth_into_channels(const TensorView& v) {
  if (!is_3d(v.layout())) not_foldable(v, "not a 3-D layout");
  if (is_blocked(v.layout()) && v.shape().c % kChannelBlock != 0)
    not_foldable(v, "blocked fold needs C % 16 == 0");
  if (v.cstride() != v.dstride() * v.shape().d) not_foldable(v, "channel stride is not dense");
  const Shape s = v.shape();
  const Layout l2 = v.layout() == Layout::Nc16dhw ? Layout::Nc16hw : Layout::Nchw;
  TensorView f(v.data(), l2, Shape{s.n, s.c * s.d, 1, s.h, s.w});
  return f.with_strides(v.nstride(), v.dstride());
}

TensorView unfold_channels_into_depth(const TensorView& v, int depth) {
  const Shape s = v.shape();
  const bool blocked = is_blocked(v.layout());
  const int unit = blocked ? depth * kChannelBlock : depth;
  if (is_3d(v.layout()) || depth <= 0 || s.c % unit != 0 || v.cstride() != v.dstride()) {
    std::ostringstream os;
    os << "cannot unfold a " << to_string(v.layout()) << " tensor of shape " << to_string(s)
       << " into depth " << depth;
    throw Error(ErrorCode::InvalidArgument, os.str(), "unfold_channels_into_depth");
  }
  const Layout l3 = blocked ? Layout::Nc16dhw : Layout::Ncdhw;
  TensorView u(v.data(), l3, Shape{s.n, s.c / depth, depth, s.h, s.w});
  return u.with_strides(v.nstride(), v.cstride() * depth);
}

void reorder(const TensorView& src, const TensorView& dst) {
  require_shape("reorder", "dst", src.shape(), dst.shape());
  const Shape s = src.shape();
  if (is_blocked(dst.layout())) {
    // Zero the padding lanes of the last block, which the element loop never writes.
    const int c_pad = round_up_channels(s.c);
    for (int n = 0; n < s.n; ++n)
      for (int c = s.c; c < c_pad; ++c)
        for (int z = 0; z < s.d; ++z)
          for (int y = 0; y < s.h; ++y)
            for (int x = 0; x < s.w; ++x) dst.data()[dst.offset(n, c, z, y, x)] = 0.0f;
  }
  for (int n = 0; n < s.n; ++n)
    for (int c = 0; c < s.c; ++c)
      for (int z = 0; z < s.d; ++z)
        for (int y = 0; y < s.h; ++y)
          for (int x = 0; x < s.w; ++x) dst.at(n, c, z, y, x) = src.at(n, c, z, y, x);
}

void fill(const TensorView& dst, float value) noexcept {
  const Shape s = dst.shape();
  const std::int64_t plane = s.spatial() * dst.wstride();
  for (int n = 0; n < s.n; ++n)
    for (int cb = 0; cb < dst.channel_blocks(); ++cb) {
      float* p = dst.data() + n * dst.nstride() + cb * dst.cstride();
      std::fill(p, p + plane, value);
    }
}

void require_shape(const char* op, const char* tensor, const Shape& expected,
                   const Shape& actual) {
  if (expected == actual) return;
  std::ostringstream os;
  os << op << ": tensor '" << tensor << "' has shape " << to_string(actual) << ", expected "
     << to_string(expected);
  throw Error(ErrorCode::InvalidArgument, os.str(), op);
}

void require_layout(const char* op, const char* tensor, Layout expected, Layout actual) {
  if (expected == actual) return;
  std::ostringstream os;
  os << op << ": tensor '" << tensor << "' has layout " << to_string(actual) << ", expected "
     << to_string(expected);
  throw Error(ErrorCode::InvalidArgument, os.str(), op);
}

}  // namespace henav::ssc
