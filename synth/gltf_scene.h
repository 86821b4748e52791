// glTF 2.0 scenes (.gltf with .bin and image files, or .glb) loaded with
// tinygltf into a Scene: the default scene's node hierarchy is flattened
// (matrix or TRS per node, parent * child), indexed or non-indexed
// TRIANGLES / TRIANGLE_STRIP / TRIANGLE_FAN primitives become triangle lists
// in world, with TEXCOORD_0, COLOR_0 (float or normalized integers), the
// material's baseColorFactor and baseColorTexture with its sampler (mipmaps
// when the min filter asks for them; glTF's undefined filters default to
// LINEAR / LINEAR_MIPMAP_LINEAR, wraps to REPEAT).
#pragma once

#include <string>

#include "synth/scene.h"

namespace mvg::synth {

// False with `error` naming the cause: unreadable file or bad JSON, a missing
// buffer or texture file, an unsupported primitive mode (points, lines), an
// accessor of the wrong type, a texture that uses a TEXCOORD other than 0, or
// a scene without triangles.
bool LoadGltfScene(const std::string& path, Scene* scene, std::string* error);

}  // namespace mvg::synth
