#include <osteon/anatomy/frames.hpp>
#include <osteon/anatomy/generator.hpp>
#include <osteon/drivers/socketcan.hpp>
#include <osteon/hil_mocks/mock_transports.hpp>
#include <osteon/outputs/udp.hpp>
#include <osteon/rt_core/frame.hpp>
#include <osteon_client.h>

#include <cstdio>

int main() {
  osteon::Frame f;
  if (osteon::orthonormality_error(f) != 0.0) return 1;
  auto frames = osteon::compute_frames(osteon::generate_skeleton({.target_vertices = 2000}).anatomy,
                                       osteon::builtin_recipe());
  if (!frames || frames->size() != 13) return 2;
  osteon::MockCanBus bus(4);
  osteon::CanFrame cf;
  cf.id = 0x10;
  osteon::CanFrame out[2];
  if (!bus.push(cf) || bus.receive(out) != 1 || out[0].id != 0x10) return 3;
  (void)osteon::open_socketcan({.interface = "vcan0"});  // links the real driver (may fail here)
  auto udp = osteon::make_udp_output({.port = 9}, {"hips"});  // links the outputs
  if (!udp || osteon_client_abi_version() != OSTEON_CLIENT_ABI_VERSION) return 4;
  std::printf("%zu bones, hips at y=%.3f\n", frames->size(), (*frames)[0].frame.centre.y);
  return 0;
}
