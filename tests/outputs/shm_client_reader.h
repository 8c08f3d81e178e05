/* A C client of osteon_client.h (compiled as C99: shm_client_reader.c), driven by shm_test.cpp. */
#ifndef OSTEON_TEST_SHM_CLIENT_READER_H
#define OSTEON_TEST_SHM_CLIENT_READER_H
#include <osteon_client.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The value every field of frame `seq` holds in the concurrency test (exact in a double). */
double osteon_test_value(uint64_t seq, uint32_t bone, uint32_t field);

/* Opens `name` and returns the status (the client is closed again). */
int osteon_test_open_status(const char* name);

/* One read into *out, the bone names into names (bone_count entries). Returns the status. */
int osteon_test_read_once(const char* name, osteon_pose* out, char names[][OSTEON_BONE_NAME_SIZE],
                          uint32_t* bone_count);

typedef struct osteon_test_stats {
  long ok;           /* consistent reads */
  long no_data;
  long busy;         /* gave up after the retries */
  long inconsistent; /* a read mixing two frames (must stay 0) */
  long backwards;    /* seq going back (must stay 0) */
  uint64_t first_seq, last_seq;
  uint64_t torn; /* attempts the client retried (osteon_client_torn_reads) */
} osteon_test_stats;

/* Reads `name` `reads` times while another thread writes; checks every read against
 * osteon_test_value. Returns the open status. */
int osteon_test_read_concurrently(const char* name, long reads, osteon_test_stats* stats);

#ifdef __cplusplus
}
#endif
#endif
