#pragma once
// Shared-memory output: POSIX shm /osteon-<name> holding the latest pose under a seqlock, in
// the layout of osteon_client.h (magic, ABI version, bone count and names, then the pose). Read
// it with the C library osteon::client (osteon_client_open / _read).
//
// The writer is publish() itself, on the real-time thread: a seqlock write is wait-free (two
// stores of the sequence and a bounded copy of 40 + 64 * bones bytes into memory mapped and
// pre-faulted at start(), no system call, no lock, never waiting for a reader), so a worker
// thread and a ring would only add a copy and a frame of latency. Readers retry torn reads.
#include <osteon/outputs/output.hpp>

#include <string>

namespace osteon {

struct ShmOptions {
  std::string name = "osteon";   // segment /osteon-<name>; letters, digits, '_', '-', '.'
  double rate_hz = 0.0;          // <= 0: every published frame
  bool unlink_on_stop = true;    // shm_unlink at stop() (readers keep their mapping)
  bool lock_memory = true;       // mlock the mapping (best effort: failure is ignored)
};

// Bone names must be at most 31 bytes.
[[nodiscard]] Result<std::unique_ptr<Output>> make_shm_output(ShmOptions options, std::vector<std::string> bone_names);

}  // namespace osteon
