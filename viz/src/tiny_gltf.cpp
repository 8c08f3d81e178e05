// tinygltf's implementation, compiled once (Debian's libtinygltf-dev header; images disabled by
// the target's compile definitions: osteon writes and reads geometry only).
#define TINYGLTF_IMPLEMENTATION
#include <tiny_gltf.h>
