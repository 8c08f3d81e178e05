/* osteon_client.c: the reader side of osteon's shared-memory pose (see osteon_client.h). C99 with
 * the GCC/Clang __atomic builtins (the same operations the C++ writer does through
 * std::atomic_ref). */
#define _POSIX_C_SOURCE 200809L
#define OSTEON_CLIENT_BUILDING 1
#include "osteon_client.h"

#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

struct osteon_client {
  const osteon_shm_segment* seg;
  size_t mapped;
  uint32_t bone_count;
  uint32_t words; /* pose words the writer updates: header + bone_count bones */
  uint64_t torn;  /* attempts lost to a concurrent write (diagnostics) */
};

static void set_err(int* err, int v) {
  if (err) *err = v;
}

static int valid_name(const char* name) {
  size_t n = 0;
  if (!name) return 0;
  for (; name[n]; ++n) {
    const char c = name[n];
    if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
          c == '-' || c == '.'))
      return 0;
  }
  return n > 0 && n <= 200;
}

osteon_client* osteon_client_open(const char* name, int* err) {
  char path[224];
  struct stat st;
  void* p;
  const osteon_shm_segment* seg;
  osteon_client* c;
  int fd;
  if (!valid_name(name)) {
    set_err(err, OSTEON_ERR_ARGUMENT);
    return NULL;
  }
  strcpy(path, "/osteon-");
  strcat(path, name);
  fd = shm_open(path, O_RDONLY, 0);
  if (fd < 0) {
    set_err(err, errno == ENOENT ? OSTEON_ERR_NOT_FOUND : OSTEON_ERR_SYSTEM);
    return NULL;
  }
  if (fstat(fd, &st) != 0) {
    const int e = errno;
    close(fd);
    errno = e;
    set_err(err, OSTEON_ERR_SYSTEM);
    return NULL;
  }
  if ((size_t)st.st_size < 2 * sizeof(uint32_t)) {
    close(fd);
    set_err(err, OSTEON_ERR_BAD_MAGIC);
    return NULL;
  }
  p = mmap(NULL, (size_t)st.st_size, PROT_READ, MAP_SHARED, fd, 0);
  close(fd);
  if (p == MAP_FAILED) {
    set_err(err, OSTEON_ERR_SYSTEM);
    return NULL;
  }
  seg = (const osteon_shm_segment*)p;
  /* magic first (acquire: pairs with the writer's release store after initialisation) */
  if (__atomic_load_n(&seg->magic, __ATOMIC_ACQUIRE) != OSTEON_SHM_MAGIC) {
    munmap(p, (size_t)st.st_size);
    set_err(err, OSTEON_ERR_BAD_MAGIC);
    return NULL;
  }
  if (seg->abi_version != OSTEON_CLIENT_ABI_VERSION) {
    munmap(p, (size_t)st.st_size);
    set_err(err, OSTEON_ERR_ABI_MISMATCH);
    return NULL;
  }
  if ((size_t)st.st_size < sizeof(osteon_shm_segment) || seg->segment_size != sizeof(osteon_shm_segment) ||
      seg->max_bones != OSTEON_MAX_BONES || seg->name_size != OSTEON_BONE_NAME_SIZE ||
      seg->bone_count > OSTEON_MAX_BONES) {
    munmap(p, (size_t)st.st_size);
    set_err(err, OSTEON_ERR_TRUNCATED);
    return NULL;
  }
  c = (osteon_client*)malloc(sizeof *c);
  if (!c) {
    munmap(p, (size_t)st.st_size);
    set_err(err, OSTEON_ERR_NO_MEMORY);
    return NULL;
  }
  c->seg = seg;
  c->mapped = (size_t)st.st_size;
  c->bone_count = seg->bone_count;
  c->torn = 0;
  c->words = (uint32_t)((offsetof(osteon_pose, bones) + c->bone_count * sizeof(osteon_bone_pose)) / 4u);
  set_err(err, OSTEON_OK);
  return c;
}

int osteon_client_read(osteon_client* client, osteon_pose* out) {
  int attempt;
  if (!client || !out) return OSTEON_ERR_ARGUMENT;
  for (attempt = 0; attempt < OSTEON_CLIENT_RETRIES; ++attempt) {
    uint32_t i;
    int spin;
    unsigned char* dst = (unsigned char*)out;
    uint32_t s1 = __atomic_load_n(&client->seg->sequence, __ATOMIC_ACQUIRE);
    if (s1 == 0) return OSTEON_ERR_NO_DATA;
    /* The writer is writing (a few microseconds): spin a bounded while for it to finish. */
    for (spin = 0; (s1 & 1u) && spin < OSTEON_CLIENT_SPINS; ++spin)
      s1 = __atomic_load_n(&client->seg->sequence, __ATOMIC_ACQUIRE);
    if (s1 & 1u) {
      ++client->torn;
      continue;
    }
    for (i = 0; i < client->words; ++i) {
      const uint32_t w = __atomic_load_n(&client->seg->pose_words[i], __ATOMIC_RELAXED);
      memcpy(dst + 4u * i, &w, 4);
    }
    __atomic_thread_fence(__ATOMIC_ACQUIRE);
    if (__atomic_load_n(&client->seg->sequence, __ATOMIC_RELAXED) == s1) {
      memset(dst + 4u * client->words, 0, sizeof(osteon_pose) - 4u * client->words);
      return OSTEON_OK;
    }
    ++client->torn;
  }
  return OSTEON_ERR_BUSY;
}

uint64_t osteon_client_torn_reads(const osteon_client* client) { return client ? client->torn : 0u; }

uint32_t osteon_client_abi_version(void) { return OSTEON_CLIENT_ABI_VERSION; }

uint32_t osteon_client_bone_count(const osteon_client* client) { return client ? client->bone_count : 0u; }

const char* osteon_client_bone_name(const osteon_client* client, uint32_t i) {
  if (!client || i >= client->bone_count) return NULL;
  return client->seg->bone_names[i];
}

const char* osteon_client_status_string(int status) {
  switch (status) {
    case OSTEON_OK: return "ok";
    case OSTEON_ERR_ARGUMENT: return "bad argument (null pointer or invalid segment name)";
    case OSTEON_ERR_NOT_FOUND: return "no such shared-memory segment (is the osteon daemon running?)";
    case OSTEON_ERR_SYSTEM: return "system error opening or mapping the segment (see errno)";
    case OSTEON_ERR_BAD_MAGIC: return "not an osteon pose segment (bad magic, or not initialised yet)";
    case OSTEON_ERR_ABI_MISMATCH: return "ABI version mismatch between the writer and this client library";
    case OSTEON_ERR_TRUNCATED: return "segment smaller than or inconsistent with its header";
    case OSTEON_ERR_NO_DATA: return "no pose written yet";
    case OSTEON_ERR_BUSY: return "every read attempt was torn by a concurrent write";
    case OSTEON_ERR_NO_MEMORY: return "out of memory";
    default: return "unknown status";
  }
}

void osteon_client_close(osteon_client* client) {
  if (!client) return;
  munmap((void*)(uintptr_t)client->seg, client->mapped);
  free(client);
}
