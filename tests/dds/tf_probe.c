/* An independent subscriber of ROS 2's /tf on Cyclone DDS's C API, knowing only ROS 2's IDL
 * (tf2_msgs/msg/dds_/TFMessage_, rosidl_dds layout) and no osteon header: what a ROS 2 node
 * would see. QoS as tf2_ros asks: rt/tf reliable, volatile, KEEP_LAST 100; rt/tf_static
 * reliable, transient-local, KEEP_LAST 1.
 *
 *   tf_probe TOPIC SECONDS IDLE_SECONDS OUT_FILE
 *
 * Prints "ready" on stdout once its reader exists, then writes every sample it takes to OUT_FILE:
 *   S <receive CLOCK_REALTIME ns> <transform count>
 *   T <stamp sec> <stamp nanosec> <frame_id> <child_frame_id> <tx> <ty> <tz> <qx> <qy> <qz> <qw>
 * and stops after SECONDS, or IDLE_SECONDS without a sample once it has had one. Exit 0, or 1
 * on a DDS error. */
#define _POSIX_C_SOURCE 200809L
#include "tf2_msgs/msg/dds_/TFMessage_.h"

#include <dds/dds.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static long long now_ns(clockid_t c) {
  struct timespec ts;
  clock_gettime(c, &ts);
  return (long long)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

int main(int argc, char** argv) {
  if (argc != 5) {
    fprintf(stderr, "usage: tf_probe TOPIC SECONDS IDLE_SECONDS OUT_FILE\n");
    return 2;
  }
  const char* topic_name = argv[1];
  const double seconds = atof(argv[2]);
  const double idle = atof(argv[3]);
  FILE* out = fopen(argv[4], "w");
  if (out == NULL) return 1;
  const int is_static = strcmp(topic_name, "rt/tf_static") == 0;
  dds_entity_t pp = dds_create_participant(DDS_DOMAIN_DEFAULT, NULL, NULL);
  if (pp < 0) {
    fprintf(stderr, "tf_probe: participant: %s\n", dds_strretcode(pp));
    return 1;
  }
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_durability(qos, is_static ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, is_static ? 1 : 100);
  dds_entity_t topic = dds_create_topic(pp, &tf2_msgs_msg_dds__TFMessage__desc, topic_name, qos, NULL);
  dds_entity_t reader = topic < 0 ? topic : dds_create_reader(pp, topic, qos, NULL);
  dds_delete_qos(qos);
  if (reader < 0) {
    fprintf(stderr, "tf_probe: reader: %s\n", dds_strretcode(reader));
    return 1;
  }
  dds_entity_t ws = dds_create_waitset(pp);
  dds_entity_t rc = dds_create_readcondition(reader, DDS_ANY_STATE);
  dds_waitset_attach(ws, rc, 0);
  printf("ready\n");
  fflush(stdout);
  const long long t0 = now_ns(CLOCK_MONOTONIC);
  long long last = 0;
  enum { kMax = 64 };
  void* samples[kMax];
  dds_sample_info_t infos[kMax];
  for (;;) {
    const long long t = now_ns(CLOCK_MONOTONIC);
    if ((double)(t - t0) * 1e-9 >= seconds) break;
    if (last != 0 && (double)(t - last) * 1e-9 >= idle) break;
    dds_waitset_wait(ws, NULL, 0, DDS_MSECS(50));
    for (;;) {
      memset(samples, 0, sizeof samples);
      const dds_return_t n = dds_take(reader, samples, infos, kMax, kMax);
      if (n <= 0) break;
      const long long recv = now_ns(CLOCK_REALTIME);
      last = now_ns(CLOCK_MONOTONIC);
      for (int i = 0; i < n; ++i) {
        if (!infos[i].valid_data) continue;
        const tf2_msgs_msg_dds__TFMessage_* m = (const tf2_msgs_msg_dds__TFMessage_*)samples[i];
        fprintf(out, "S %lld %u\n", recv, m->transforms_._length);
        for (uint32_t k = 0; k < m->transforms_._length; ++k) {
          const geometry_msgs_msg_dds__TransformStamped_* ts = &m->transforms_._buffer[k];
          fprintf(out, "T %d %u %s %s %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", ts->header_.stamp_.sec_,
                  ts->header_.stamp_.nanosec_, ts->header_.frame_id_, ts->child_frame_id_,
                  ts->transform_.translation_.x_, ts->transform_.translation_.y_, ts->transform_.translation_.z_,
                  ts->transform_.rotation_.x_, ts->transform_.rotation_.y_, ts->transform_.rotation_.z_,
                  ts->transform_.rotation_.w_);
        }
      }
      dds_return_loan(reader, samples, n);
    }
  }
  fclose(out);
  dds_delete(pp);
  return 0;
}
