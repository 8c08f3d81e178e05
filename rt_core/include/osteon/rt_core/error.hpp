#pragma once
// Load-time errors: one message that names the file and, where one is at fault, the region,
// bone, key or line. Load-time functions return Result<T>; nothing at load time throws
// across the library boundary.
#include <cstddef>
#include <expected>
#include <string>
#include <utility>

namespace osteon {

enum class ErrorKind {
  io,          // file missing or unreadable
  parse,       // malformed file (syntax)
  invalid,     // well-formed but semantically wrong (unknown parent, bad index, ...)
  geometry,    // degenerate geometry (parallel axes, coplanar sphere points, small cap)
  internal,    // an internal failure (an exception caught at an API boundary: allocation, ...)
};

struct Error {
  ErrorKind kind = ErrorKind::invalid;
  std::string message;  // complete, ready to print: "<file>: region 'ilium_l': ..."
  // Where, as fields (tests compare these, not substrings of `message`); empty / 0: not known.
  std::string file;     // the file at fault (an included file's own path)
  std::size_t line = 0;
  std::string key;      // "loop.rate_hz", "counts_per_rev", "transports[1].kind"
  std::string region;
  std::string bone;
  std::string channel;
};

template <class T>
using Result = std::expected<T, Error>;

[[nodiscard]] inline std::unexpected<Error> fail(ErrorKind kind, std::string message) {
  return std::unexpected<Error>(Error{kind, std::move(message)});
}

}  // namespace osteon
