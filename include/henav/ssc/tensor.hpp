#pragma once
// Dense f32 tensor views for henav::ssc.
//
// A TensorView never owns memory: activations live in an Arena (arena.hpp) that is sized once
// per input shape, so views are cheap values that kernels receive by const reference.
//
// Layouts (batch N, channels C, depth D = z, height H = y, width W = x):
//   Nchw / Ncdhw      PyTorch's plain layouts; the reference kernels' native form.
//   Nc16hw / Nc16dhw  channel-blocked ("nChw16c"): [N][ceil(C/16)][D][H][W][16]. The optimised
//                     kernels use only these; channels C..round_up(C,16) are padding and are
//                     kept at zero by every kernel that writes a blocked tensor.
// Strides are in floats. The spatial part is always dense (W fastest); the batch stride and the
// channel(-block) stride may be larger than dense, which makes channel slices (U-Net concat
// halves) zero-copy views of one buffer.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

#include "henav/core/status.hpp"
#include "henav/export.hpp"

namespace henav::ssc {

enum class Layout : std::uint8_t { Nchw, Ncdhw, Nc16hw, Nc16dhw };

inline constexpr int kChannelBlock = 16;

HENAV_API const char* to_string(Layout layout) noexcept;

constexpr bool is_blocked(Layout l) noexcept { return l == Layout::Nc16hw || l == Layout::Nc16dhw; }
constexpr bool is_3d(Layout l) noexcept { return l == Layout::Ncdhw || l == Layout::Nc16dhw; }
constexpr int round_up_channels(int c) noexcept {
  return (c + kChannelBlock - 1) / kChannelBlock * kChannelBlock;
}

// Logical shape. 2-D layouts have d == 1.
struct Shape {
  int n = 1, c = 1, d = 1, h = 1, w = 1;

  std::int64_t spatial() const noexcept { return std::int64_t{d} * h * w; }
  std::int64_t numel() const noexcept { return std::int64_t{n} * c * spatial(); }
  bool operator==(const Shape& o) const noexcept {
    return n == o.n && c == o.c && d == o.d && h == o.h && w == o.w;
  }
  bool operator!=(const Shape& o) const noexcept { return !(*this == o); }
};

HENAV_API std::string to_string(const Shape& s);

// Shape of the storage a dense tensor of this layout needs, in floats (blocked layouts count
// the channel padding). Use it to size arena buffers.
HENAV_API std::int64_t storage_floats(Layout layout, const Shape& shape) noexcept;
inline std::size_t storage_bytes(Layout layout, const Shape& shape) noexcept {
  return static_cast<std::size_t>(storage_floats(layout, shape)) * sizeof(float);
}

class HENAV_API TensorView {
 public:
  TensorView() = default;
  // Dense view over `data` (at least storage_floats(layout, shape) floats).
  TensorView(float* data, Layout layout, Shape shape) noexcept;

  float* data() const noexcept { return data_; }
  Layout layout() const noexcept { return layout_; }
  const Shape& shape() const noexcept { return shape_; }
  bool empty() const noexcept { return data_ == nullptr; }

  // Strides in floats. cstride: between channels (plain) or channel blocks (blocked).
  std::int64_t nstride() const noexcept { return nstride_; }
  std::int64_t cstride() const noexcept { return cstride_; }
  std::int64_t dstride() const noexcept { return std::int64_t{shape_.h} * hstride(); }
  std::int64_t hstride() const noexcept { return std::int64_t{shape_.w} * wstride(); }
  std::int64_t wstride() const noexcept { return is_blocked(layout_) ? kChannelBlock : 1; }
  int channel_blocks() const noexcept {
    return is_blocked(layout_) ? round_up_channels(shape_.c) / kChannelBlock : shape_.c;
  }

  // Offset in floats of element (n, c, z, y, x); for tests, references and glue, not hot loops.
  std::int64_t offset(int n, int c, int z, int y, int x) const noexcept {
    const int cb = is_blocked(layout_) ? kChannelBlock : 1;
    return n * nstride_ + (c / cb) * cstride_ + z * dstride() + y * hstride() + x * wstride() +
           (c % cb);
  }
  float& at(int n, int c, int z, int y, int x) const noexcept {
    return data_[offset(n, c, z, y, x)];
  }

  // True when the view covers exactly storage_floats() contiguous floats.
  bool is_contiguous() const noexcept;

  // Zero-copy slice of channels [c0, c0 + count). Blocked layouts need c0 % 16 == 0 and
  // (c0 + count == c or count % 16 == 0). Throws henav::Error(InvalidArgument) otherwise.
  TensorView channel_slice(int c0, int count) const;

  // Same storage, different strides: used for views into a larger buffer.
  TensorView with_strides(std::int64_t nstride, std::int64_t cstride) const noexcept {
    TensorView v = *this;
    v.nstride_ = nstride;
    v.cstride_ = cstride;
    return v;
  }

 private:
  float* data_ = nullptr;
  Layout layout_ = Layout::Nchw;
  Shape shape_{};
  std::int64_t nstride_ = 0;
  std::int64_t cstride_ = 0;
};

// ---- BEV fold: 3-D [N, C, D, H, W] viewed as 2-D [N, C*D, H, W], zero-copy ----
//
// Ncdhw -> Nchw: folded channel = c*D + z, exactly PyTorch's view(B, C*D, H, W).
// Nc16dhw -> Nc16hw (C % 16 == 0): folded channel = (c/16*D + z)*16 + c%16, i.e. the blocked
// memory read as Cb*D blocks. That is a fixed permutation of PyTorch's order; the consumer of
// a folded blocked view (a 1x1 conv, a CCA) absorbs it by permuting its weights at create
// time with folded_channel_index(). Throws henav::Error(InvalidArgument) if the view is not
// foldable (a 2-D layout, C % 16 != 0 for blocked, or a channel stride that is not dense).
HENAV_API TensorView fold_depth_into_channels(const TensorView& v);
// Inverse: [N, C*D, H, W] back to [N, C, D, H, W] with the given depth.
HENAV_API TensorView unfold_channels_into_depth(const TensorView& v, int depth);

// Folded channel index of (c, z) for a tensor of layout `layout3d` (Ncdhw or Nc16dhw) with
// depth `depth`. Permute weights with it when consuming a folded blocked view.
constexpr int folded_channel_index(Layout layout3d, int depth, int c, int z) noexcept {
  return layout3d == Layout::Nc16dhw
             ? ((c / kChannelBlock) * depth + z) * kChannelBlock + c % kChannelBlock
             : c * depth + z;
}

// ---- Layout conversion (boundary glue and tests; allocation-free, single-threaded) ----
// Copies every logical element; blocked destinations get zero channel padding.
// Throws henav::Error(InvalidArgument) when the logical shapes differ.
HENAV_API void reorder(const TensorView& src, const TensorView& dst);
// Fills the whole storage (padding included) with `value` (0 keeps blocked padding valid).
HENAV_API void fill(const TensorView& dst, float value) noexcept;

// Shape check used by every op's prepare step: throws henav::Error(InvalidArgument) naming
// the op, the tensor and both shapes when they differ.
HENAV_API void require_shape(const char* op, const char* tensor, const Shape& expected,
                             const Shape& actual);
HENAV_API void require_layout(const char* op, const char* tensor, Layout expected,
                              Layout actual);

}  // namespace henav::ssc
