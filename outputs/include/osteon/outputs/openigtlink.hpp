#pragma once
// OpenIGTLink output: a TCP server streaming one TDATA (tracking data) message per kept frame,
// one element per bone (name = bone name, type 6D, its 4x4 local -> world transform), to every
// connected client. Positions are converted to millimetres; the anatomy's frame is passed through
// unless a conversion is configured. Clients come and go; one that disconnects (or errors) is
// dropped without affecting the others. Messages clients send are read and ignored.
#include <osteon/outputs/build_info.hpp>
#include <osteon/outputs/output.hpp>

#include <string>

namespace osteon {

enum class FrameConversion : std::uint8_t {
  none,        // the anatomy's world frame as is
  lps_to_ras,  // negate x and y (positions), R' = D R D with D = diag(-1, -1, 1); = ras_to_lps
  ras_to_lps,
};

struct OpenIGTLinkOptions {
  std::string bind_address = "127.0.0.1";  // IPv4; "0.0.0.0" for every interface
  std::uint16_t port = 18944;              // 0: an ephemeral port (see Output::local_port)
  double rate_hz = 60.0;                   // messages per second (from the frames' t_ns); <= 0: all
  double millimetres_per_unit = 1000.0;    // anatomy units -> mm (metres: 1000)
  FrameConversion conversion = FrameConversion::none;
  std::string device_name = "osteon";      // the messages' device name (<= 20 bytes)
  std::size_t ring_capacity = 64;          // frames (rounded up to a power of two)
};

// Bone names must be at most 20 bytes (TDATA's name field). Without OpenIGTLink in the build
// (kHaveOpenIGTLink false) this returns an error saying so.
[[nodiscard]] Result<std::unique_ptr<Output>> make_openigtlink_output(OpenIGTLinkOptions options,
                                                                      std::vector<std::string> bone_names);

}  // namespace osteon
