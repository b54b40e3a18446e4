#include "henav/sim/semantic.hpp"

namespace henav::sim {

std::string_view to_string(SemanticClass cls) noexcept {
  switch (cls) {
    case SemanticClass::Empty: return "empty";
    case SemanticClass::Floor: return "floor";
    case SemanticClass::Wall: return "wall";
    case SemanticClass::Pillar: return "pillar";
    case SemanticClass::Ring: return "ring";
    case SemanticClass::Barrier: return "barrier";
    case SemanticClass::Trunk: return "trunk";
    case SemanticClass::Canopy: return "canopy";
  }
  return "unknown";
}

Rgb class_colour(SemanticClass cls) noexcept {
  switch (cls) {
    case SemanticClass::Empty: return {255, 255, 255};
    case SemanticClass::Floor: return {190, 180, 160};
    case SemanticClass::Wall: return {110, 110, 125};
    case SemanticClass::Pillar: return {70, 90, 160};
    case SemanticClass::Ring: return {230, 140, 20};
    case SemanticClass::Barrier: return {200, 40, 40};
    case SemanticClass::Trunk: return {120, 75, 35};
    case SemanticClass::Canopy: return {50, 150, 60};
  }
  return {0, 0, 0};
}

}  // namespace henav::sim
