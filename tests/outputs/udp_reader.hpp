#pragma once
// A UDP pose stream receiver written from docs/udp-pose-stream.md alone (not osteon's code):
// shared by the output's tests and the end-to-end test of `osteon run`.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <bit>
#include <cstdint>
#include <cstring>
#include <vector>

namespace osteon::test::udp {

// ---- the independent decoder: little-endian fields at the documented offsets ----
template <class U>
U le(const unsigned char* p) {
  U v = 0;
  for (std::size_t i = 0; i < sizeof(U); ++i) v = static_cast<U>(v | (static_cast<U>(p[i]) << (8 * i)));
  return v;
}
double le_f64(const unsigned char* p) { return std::bit_cast<double>(le<std::uint64_t>(p)); }

struct Bone {
  std::uint16_t id;
  double position[3];
  double rotation[4];
  std::uint8_t flags;
};
struct Packet {
  char magic[5] = {};
  std::uint16_t version = 0, flags = 0, record_size = 0;
  std::uint64_t seq = 0;
  std::int64_t t_ns = 0, wall_ns_first = 0;
  std::uint32_t bone_count = 0;
  std::vector<Bone> bones;
};

bool decode(const unsigned char* p, std::size_t n, Packet& out) {
  if (n < 40) return false;
  std::memcpy(out.magic, p, 4);
  out.version = le<std::uint16_t>(p + 4);
  out.flags = le<std::uint16_t>(p + 6);
  out.seq = le<std::uint64_t>(p + 8);
  out.t_ns = static_cast<std::int64_t>(le<std::uint64_t>(p + 16));
  out.wall_ns_first = static_cast<std::int64_t>(le<std::uint64_t>(p + 24));
  out.bone_count = le<std::uint32_t>(p + 32);
  out.record_size = le<std::uint16_t>(p + 36);
  if (n != 40 + 64 * static_cast<std::size_t>(out.bone_count)) return false;
  for (std::uint32_t i = 0; i < out.bone_count; ++i) {
    const unsigned char* b = p + 40 + 64 * i;
    Bone bone{};
    bone.id = le<std::uint16_t>(b);
    for (int k = 0; k < 3; ++k) bone.position[k] = le_f64(b + 4 + 8 * k);
    for (int k = 0; k < 4; ++k) bone.rotation[k] = le_f64(b + 28 + 8 * k);
    bone.flags = b[60];
    out.bones.push_back(bone);
  }
  return true;
}

struct Receiver {
  int fd = -1;
  std::uint16_t port = 0;
  Receiver() {
    fd = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = 0;
    EXPECT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    socklen_t len = sizeof a;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    port = ntohs(a.sin_port);
    timeval tv{30, 0};  // generous: sanitizers, emulation
    ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    int big = 1 << 20;
    ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &big, sizeof big);
  }
  ~Receiver() { ::close(fd); }
  bool receive(Packet& p) {
    unsigned char buf[65536];
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) return false;
    p = Packet{};
    return decode(buf, static_cast<std::size_t>(n), p);
  }
};

}  // namespace osteon::test::udp
