/* A C99 client of the shared-memory pose: only osteon_client.h and libosteon_client. */
#include "shm_client_reader.h"

#include <stdlib.h>
#include <string.h>

double osteon_test_value(uint64_t seq, uint32_t bone, uint32_t field) {
  /* an integer below 2^53: exact, and different for every (seq, bone, field) */
  return (double)(seq * 1024u + bone * 8u + field);
}

int osteon_test_open_status(const char* name) {
  int err = -1;
  osteon_client* c = osteon_client_open(name, &err);
  if (c) osteon_client_close(c);
  return err;
}

int osteon_test_read_once(const char* name, osteon_pose* out, char names[][OSTEON_BONE_NAME_SIZE],
                          uint32_t* bone_count) {
  int err = 0;
  uint32_t i;
  osteon_client* c = osteon_client_open(name, &err);
  if (!c) return err;
  *bone_count = osteon_client_bone_count(c);
  for (i = 0; i < *bone_count; ++i) {
    strncpy(names[i], osteon_client_bone_name(c, i), OSTEON_BONE_NAME_SIZE - 1);
    names[i][OSTEON_BONE_NAME_SIZE - 1] = '\0';
  }
  err = osteon_client_read(c, out);
  osteon_client_close(c);
  return err;
}

static int consistent(const osteon_pose* p) {
  uint32_t b, k;
  if (p->t_ns != (int64_t)(p->seq * 1000000u)) return 0;
  for (b = 0; b < p->bone_count; ++b) {
    for (k = 0; k < 3; ++k)
      if (p->bones[b].position[k] != osteon_test_value(p->seq, b, k)) return 0;
    for (k = 0; k < 4; ++k)
      if (p->bones[b].rotation[k] != osteon_test_value(p->seq, b, 3 + k)) return 0;
    if (p->bones[b].flags != (uint32_t)((p->seq + b) % 8u)) return 0;
  }
  return 1;
}

int osteon_test_read_concurrently(const char* name, long reads, osteon_test_stats* stats) {
  int err = 0;
  long r;
  osteon_pose* pose;
  osteon_client* c = osteon_client_open(name, &err);
  memset(stats, 0, sizeof *stats);
  if (!c) return err;
  pose = (osteon_pose*)malloc(sizeof *pose);
  if (!pose) {
    osteon_client_close(c);
    return OSTEON_ERR_NO_MEMORY;
  }
  for (r = 0; r < reads; ++r) {
    const int s = osteon_client_read(c, pose);
    if (s == OSTEON_ERR_NO_DATA) {
      ++stats->no_data;
    } else if (s == OSTEON_ERR_BUSY) {
      ++stats->busy;
    } else if (s == OSTEON_OK) {
      if (!consistent(pose) || pose->bone_count != osteon_client_bone_count(c)) {
        ++stats->inconsistent;
      } else {
        if (stats->ok == 0) stats->first_seq = pose->seq;
        if (stats->ok > 0 && pose->seq < stats->last_seq) ++stats->backwards;
        stats->last_seq = pose->seq;
        ++stats->ok;
      }
    }
  }
  stats->torn = osteon_client_torn_reads(c);
  free(pose);
  osteon_client_close(c);
  return OSTEON_OK;
}
