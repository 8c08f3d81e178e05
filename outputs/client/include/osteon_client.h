/* osteon_client.h: read the latest bone pose that an osteon daemon publishes in POSIX shared
 * memory (/dev/shm/osteon-<name>). C99, no dependencies beyond libc; one shared library
 * (libosteon_client.so, CMake target osteon::client) for a game-engine plugin (Unity, Unreal).
 *
 *   int err = 0;
 *   osteon_client* c = osteon_client_open("mannequin", &err);   // maps /osteon-mannequin
 *   if (!c) { fprintf(stderr, "%s\n", osteon_client_status_string(err)); ... }
 *   osteon_pose pose;                                          // ~4 KB: keep it off hot stacks
 *   if (osteon_client_read(c, &pose) == OSTEON_OK) { ... pose.bones[i] ... }
 *   osteon_client_close(c);
 *
 * The writer publishes through a seqlock: it never waits for readers. A read copies the pose
 * and retries when the writer was writing meanwhile (a torn read); while the writer is mid-write
 * it spins on the sequence (at most OSTEON_CLIENT_SPINS loads per attempt). After
 * OSTEON_CLIENT_RETRIES torn attempts it gives up with OSTEON_ERR_BUSY (*out is then
 * unspecified): bounded work, no lock, no system call, and the writer never waits for it.
 *
 * Pose conventions (as osteon's rt_core): positions in the anatomy's units (metres for the
 * built-in model) in the world frame; rotations are unit quaternions [w, x, y, z]; bones in the
 * model's order, parent before child; names through osteon_client_bone_name.
 *
 * Everything below the "segment layout" line is the shared-memory ABI, versioned by
 * OSTEON_CLIENT_ABI_VERSION: the writer (osteon::outputs, C++) includes this same header. */
#ifndef OSTEON_CLIENT_H
#define OSTEON_CLIENT_H

#include <stddef.h>
#include <stdint.h>

#if defined(OSTEON_CLIENT_BUILDING) && defined(__GNUC__)
#define OSTEON_CLIENT_API __attribute__((visibility("default")))
#else
#define OSTEON_CLIENT_API
#endif

#ifdef __cplusplus
extern "C" {
#endif

#define OSTEON_CLIENT_ABI_VERSION 1u
#define OSTEON_SHM_MAGIC 0x4D54534Fu /* "OSTM" as little-endian bytes */
#define OSTEON_MAX_BONES 64
#define OSTEON_BONE_NAME_SIZE 32 /* bytes, NUL included: names up to 31 bytes */
#define OSTEON_CLIENT_RETRIES 100 /* copies torn by a concurrent write before OSTEON_ERR_BUSY */
#define OSTEON_CLIENT_SPINS 4096  /* loads of the sequence while the writer is mid-write, per try */

/* Bone flags (same values as osteon::kBoneStale / kBoneClamped / kBoneFaulted). */
#define OSTEON_BONE_STALE 1u
#define OSTEON_BONE_CLAMPED 2u
#define OSTEON_BONE_FAULTED 4u

/* Status codes. */
enum {
  OSTEON_OK = 0,
  OSTEON_ERR_ARGUMENT = 1,     /* null pointer, bad name */
  OSTEON_ERR_NOT_FOUND = 2,    /* no such segment: is the daemon running with that name? */
  OSTEON_ERR_SYSTEM = 3,       /* open/fstat/mmap failed (errno is kept) */
  OSTEON_ERR_BAD_MAGIC = 4,    /* not an osteon segment, or not initialised yet */
  OSTEON_ERR_ABI_MISMATCH = 5, /* the writer's ABI version is not this library's */
  OSTEON_ERR_TRUNCATED = 6,    /* the segment is smaller than its header says */
  OSTEON_ERR_NO_DATA = 7,      /* no pose written yet */
  OSTEON_ERR_BUSY = 8,         /* every attempt was torn by a concurrent write */
  OSTEON_ERR_NO_MEMORY = 9
};

typedef struct osteon_bone_pose {
  double position[3]; /* anatomy units, world frame */
  double rotation[4]; /* unit quaternion w, x, y, z */
  uint32_t flags;     /* OSTEON_BONE_* */
  uint32_t reserved;
} osteon_bone_pose; /* 64 bytes */

typedef struct osteon_pose {
  uint64_t seq;          /* +1 per real-time cycle */
  int64_t t_ns;          /* CLOCK_MONOTONIC of the cycle's read */
  int64_t t_ns_first;    /* CLOCK_MONOTONIC of the first cycle */
  int64_t wall_ns_first; /* CLOCK_REALTIME of the first cycle */
  uint32_t bone_count;
  uint32_t reserved;
  osteon_bone_pose bones[OSTEON_MAX_BONES];
} osteon_pose; /* 40 + 64 * 64 bytes */

typedef struct osteon_client osteon_client;

/* Opens /osteon-<name> read-only. NULL on failure, with *err (if err is not NULL) set. */
OSTEON_CLIENT_API osteon_client* osteon_client_open(const char* name, int* err);
/* The latest consistent pose into *out. OSTEON_OK, OSTEON_ERR_NO_DATA or OSTEON_ERR_BUSY. Never
 * blocks the writer, never blocks itself (bounded retries). */
OSTEON_CLIENT_API int osteon_client_read(osteon_client* client, osteon_pose* out);
/* The ABI version this library reads (OSTEON_CLIENT_ABI_VERSION). */
OSTEON_CLIENT_API uint32_t osteon_client_abi_version(void);
/* Attempts lost to concurrent writes since open (diagnostics). */
OSTEON_CLIENT_API uint64_t osteon_client_torn_reads(const osteon_client* client);
OSTEON_CLIENT_API uint32_t osteon_client_bone_count(const osteon_client* client);
/* The name of bone i, or NULL when i >= bone count. Valid until osteon_client_close. */
OSTEON_CLIENT_API const char* osteon_client_bone_name(const osteon_client* client, uint32_t i);
OSTEON_CLIENT_API const char* osteon_client_status_string(int status);
OSTEON_CLIENT_API void osteon_client_close(osteon_client* client);

/* ---- segment layout (the ABI; the writer includes this header too) ----------------------- */
#define OSTEON_POSE_WORDS (sizeof(osteon_pose) / 4u)

typedef struct osteon_shm_segment {
  uint32_t magic;        /* OSTEON_SHM_MAGIC, stored last (release) when the segment is ready */
  uint32_t abi_version;  /* OSTEON_CLIENT_ABI_VERSION of the writer */
  uint32_t segment_size; /* sizeof(osteon_shm_segment) of the writer */
  uint32_t bone_count;
  uint32_t max_bones;    /* OSTEON_MAX_BONES */
  uint32_t name_size;    /* OSTEON_BONE_NAME_SIZE */
  uint32_t writer_pid;
  uint32_t reserved0;
  char bone_names[OSTEON_MAX_BONES][OSTEON_BONE_NAME_SIZE]; /* NUL-terminated */
  /* Seqlock: odd while the writer writes pose_words; 0: nothing written yet. Accessed with
   * atomic operations only; pose_words with relaxed atomic 32-bit loads and stores. */
  uint32_t sequence;
  uint32_t reserved1[15];
  uint32_t pose_words[OSTEON_POSE_WORDS]; /* an osteon_pose, word by word */
} osteon_shm_segment;

#ifdef __cplusplus
}
#endif

#endif /* OSTEON_CLIENT_H */
