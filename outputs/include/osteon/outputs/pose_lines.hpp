#pragma once
// Pose lines: a JSONL file, one object per kept frame, written by the worker thread with
// buffered I/O:
//   {"seq": 0, "t": 0.0, "bones": [{"name": "hips", "position": [x, y, z],
//    "rotation": [w, x, y, z], "flags": ["stale", "clamped", "fault"]}]}
// seq counts the written lines from 0; t is seconds since the first written line; every
// number has 17 significant digits ({:.17g}, with ".0" added to integral values so that -0.0
// survives a JSON parser) and round-trips a double exactly. Non-finite values are written null.
#include <osteon/outputs/output.hpp>

#include <string>

namespace osteon {

struct PoseLinesOptions {
  std::string path;                // created or truncated at start()
  double rate_hz = 0.0;            // <= 0: every published frame
  std::size_t ring_capacity = 256;
  std::size_t buffer_bytes = 1 << 16;  // stdio buffer; flushed when the ring runs empty and at stop()
};

[[nodiscard]] Result<std::unique_ptr<Output>> make_pose_lines_output(PoseLinesOptions options,
                                                                     std::vector<std::string> bone_names);

}  // namespace osteon
