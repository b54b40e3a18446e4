#pragma once
// Memory-bound dense ops: element-wise add (ResBlock skip), max pooling (MaxPool2d(2) in the
// BEV U-Net, MaxPool3d(2) in the completion branch) and bilinear upsampling with
// align_corners=True (U-Net up path). Each works on the plain and the blocked layouts; the
// loops are written so the compiler vectorises them (16 lanes of a block are contiguous), and
// they thread over channel planes or rows. All run() calls are noexcept and allocate nothing.
#include "henav/core/status.hpp"
#include "henav/export.hpp"
#include "henav/ssc/context.hpp"
#include "henav/ssc/ops/activation.hpp"
#include "henav/ssc/tensor.hpp"

namespace henav::ssc {

// y = act(a + b); a, b, y: equal shapes and layouts (y may alias a or b).
class HENAV_API AddOp {
 public:
  static AddOp create(const Activation& act);  // Sigmoid allowed
  void prepare(const Context& ctx, const TensorView& a, const TensorView& b, const TensorView& y);
  void run() const noexcept;

 private:
  Activation act_{};
  TensorView a_{}, b_{}, y_{};
  int threads_ = 1;
};

struct MaxPoolParams {
  int kernel = 2;  // window per spatial axis (D too for 3-D layouts), 1..8
  int stride = 2;  // 1..8; no padding, floor output size (PyTorch default)
  HENAV_API Status validate() const;
};

class HENAV_API MaxPoolOp {
 public:
  static MaxPoolOp create(const MaxPoolParams& params);
  Shape output_shape(const Shape& in) const noexcept;
  // x, y same layout (2-D or 3-D, plain or blocked); y's shape must be output_shape(x).
  void prepare(const Context& ctx, const TensorView& x, const TensorView& y);
  void run() const noexcept;

 private:
  MaxPoolParams params_{};
  TensorView x_{}, y_{};
  int threads_ = 1;
};

struct UpsampleBilinearParams {
  int scale = 2;  // integer factor on H and W, 1..8; align_corners = True
  HENAV_API Status validate() const;
};

class HENAV_API UpsampleBilinearOp {
 public:
  static UpsampleBilinearOp create(const UpsampleBilinearParams& params);
  Shape output_shape(const Shape& in) const noexcept;
  // 2-D layouts only (Nchw / Nc16hw).
  void prepare(const Context& ctx, const TensorView& x, const TensorView& y);
  void run() const noexcept;

 private:
  UpsampleBilinearParams params_{};
  TensorView x_{}, y_{};
  int threads_ = 1;
};

}  // namespace henav::ssc
