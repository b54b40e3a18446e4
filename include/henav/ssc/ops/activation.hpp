#pragma once
// Activations (ReLU, LeakyReLU, Sigmoid), used fused in conv epilogues and as a standalone
// element-wise op. The standalone op never writes blocked-layout padding lanes, so Sigmoid
// (sigmoid(0) = 0.5) keeps the "padding is zero" invariant.
#include <cstdint>

#include "henav/core/status.hpp"
#include "henav/export.hpp"
#include "henav/ssc/context.hpp"
#include "henav/ssc/tensor.hpp"

namespace henav::ssc {

enum class ActivationKind : std::uint8_t { None, Relu, LeakyRelu, Sigmoid };

HENAV_API const char* to_string(ActivationKind kind) noexcept;

struct Activation {
  ActivationKind kind = ActivationKind::None;
  float slope = 0.01f;  // LeakyReLU negative slope: 0.01 in the BEV U-Net, 0.1 in the sparse SFE

  static Activation none() { return {}; }
  static Activation relu() { return {ActivationKind::Relu, 0.0f}; }
  static Activation leaky_relu(float s) { return {ActivationKind::LeakyRelu, s}; }
  static Activation sigmoid() { return {ActivationKind::Sigmoid, 0.0f}; }

  // slope must be finite and in [0, 1) for LeakyRelu.
  HENAV_API Status validate() const;
};

// Scalar form, shared by every reference kernel.
inline float apply_activation(const Activation& a, float v) noexcept;

// y = act(x) element-wise; x and y have equal shapes and layouts (they may be the same view).
// No allocation, noexcept after the shape check; threads over channel planes.
class HENAV_API ActivationOp {
 public:
  static ActivationOp create(const Activation& act);  // throws Error(InvalidArgument)
  void prepare(const Context& ctx, const TensorView& x, const TensorView& y);
  void run() const noexcept;

 private:
  Activation act_{};
  TensorView x_{}, y_{};
  int threads_ = 1;
};

}  // namespace henav::ssc

#include <cmath>

inline float henav::ssc::apply_activation(const Activation& a, float v) noexcept {
  switch (a.kind) {
    case ActivationKind::None: return v;
    case ActivationKind::Relu: return v > 0.0f ? v : 0.0f;
    case ActivationKind::LeakyRelu: return v > 0.0f ? v : v * a.slope;
    case ActivationKind::Sigmoid: return 1.0f / (1.0f + std::exp(-v));
  }
  return v;
}
