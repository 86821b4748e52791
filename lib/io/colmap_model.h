// COLMAP sparse models: cameras, images and points3D as text (.txt) or binary
// (.bin), exactly COLMAP's layout (see docs/formats.md): quaternions w-first,
// cam_from_world (world-to-camera), zero-based POINT2D_IDX, 17 significant
// digits in text, little-endian binary.
#pragma once

#include <string>

#include "lib/scene/reconstruction.h"

namespace mvg {

enum class ModelFormat { kText, kBinary };

// Reads DIR/{cameras,images,points3D}.{bin,txt}: binary if all three .bin
// files exist (as COLMAP prefers), else text. On malformed input returns false
// with `error` = "FILE:LINE: what is wrong" (binary: "FILE: byte N: ..."),
// including dangling ids in either direction. Quaternions are normalized.
bool ReadColmapModel(const std::string& dir, Reconstruction* reconstruction, std::string* error);
bool ReadColmapModelText(const std::string& dir, Reconstruction* reconstruction,
                         std::string* error);
bool ReadColmapModelBinary(const std::string& dir, Reconstruction* reconstruction,
                           std::string* error);
// "txt", "bin" or "" (no complete model in DIR).
std::string DetectColmapModelFormat(const std::string& dir);

// Writes the three files atomically (each to a temporary name, all renamed
// after all were written). DIR must exist. `comment` is written as the first
// line of each text file (e.g. "mvg-model 0.1.0 convert in out"), nothing
// for binary. Points are written in id order.
bool WriteColmapModel(const Reconstruction& reconstruction, const std::string& dir,
                      ModelFormat format, std::string* error, const std::string& comment = "");

// A cameras file on its own (cameras.txt or cameras.bin, by extension), as
// calibration writes it and the two-view tools read it. Same layout and
// errors as within a model.
bool ReadColmapCameras(const std::string& path, std::map<camera_t, Camera>* cameras,
                       std::string* error);
bool WriteColmapCamerasText(const std::map<camera_t, Camera>& cameras, const std::string& path,
                            std::string* error, const std::string& comment = "");

}  // namespace mvg
