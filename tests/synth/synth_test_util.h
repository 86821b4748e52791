// Shared set-up of the synth tests: one OSMesa context per test binary.
#pragma once

#include <gtest/gtest.h>

#include <memory>

#include "synth/gl_renderer.h"

namespace mvg::synth::test {

// The process-wide renderer (contexts are costly; tests upload their scene).
inline GlRenderer& SharedGl() {
  static std::unique_ptr<GlRenderer> gl = [] {
    std::string error;
    auto renderer = GlRenderer::Create(2, &error);
    if (!renderer) {
      ADD_FAILURE() << error;
      std::abort();
    }
    return renderer;
  }();
  return *gl;
}

}  // namespace mvg::synth::test
