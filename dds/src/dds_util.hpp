#pragma once
// Cyclone DDS handles and the topics' QoS, shared by the output and the watcher.
#include <dds/dds.h>

#include <cmath>
#include <cstdint>

namespace osteon::detail {

// A participant (deleting it deletes everything it owns).
class DdsEntity {
 public:
  DdsEntity() = default;
  DdsEntity(const DdsEntity&) = delete;
  DdsEntity& operator=(const DdsEntity&) = delete;
  ~DdsEntity() { reset(); }
  void reset(dds_entity_t e = 0) noexcept {
    if (e_ > 0) dds_delete(e_);
    e_ = e;
  }
  [[nodiscard]] dds_entity_t get() const noexcept { return e_; }
  explicit operator bool() const noexcept { return e_ > 0; }

 private:
  dds_entity_t e_ = 0;
};

class DdsQos {
 public:
  DdsQos() : q_(dds_create_qos()) {}
  DdsQos(const DdsQos&) = delete;
  DdsQos& operator=(const DdsQos&) = delete;
  DdsQos(DdsQos&& o) noexcept : q_(o.q_) { o.q_ = nullptr; }
  DdsQos& operator=(DdsQos&&) = delete;
  ~DdsQos() {
    if (q_ != nullptr) dds_delete_qos(q_);
  }
  [[nodiscard]] dds_qos_t* get() const noexcept { return q_; }

 private:
  dds_qos_t* q_;
};

// osteon/skeleton: best effort, KEEP_LAST 1, deadline two publishing periods, automatic
// liveliness with the given lease (a reader learns the board is gone).
inline DdsQos skeleton_qos(double rate_hz, double lease_ms) {
  DdsQos q;
  dds_qset_reliability(q.get(), DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_durability(q.get(), DDS_DURABILITY_VOLATILE);
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, 1);
  if (rate_hz > 0) dds_qset_deadline(q.get(), static_cast<dds_duration_t>(std::llround(2e9 / rate_hz)));
  dds_qset_liveliness(q.get(), DDS_LIVELINESS_AUTOMATIC, static_cast<dds_duration_t>(std::llround(lease_ms * 1e6)));
  return q;
}
// The skeleton's reader (osteon watch): best effort, KEEP_LAST 1 per mannequin; deadline and
// lease left infinite (the offered ones are always compatible).
inline DdsQos skeleton_reader_qos() {
  DdsQos q;
  dds_qset_reliability(q.get(), DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, 1);
  return q;
}
// osteon/description and rt/tf_static: reliable, transient-local, KEEP_LAST 1 (a late joiner
// gets the last one).
inline DdsQos latched_qos() {
  DdsQos q;
  dds_qset_reliability(q.get(), DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_durability(q.get(), DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, 1);
  return q;
}
// rt/tf: reliable (tf2_ros subscribes reliable, depth 100: a best-effort writer would never
// match), volatile, KEEP_LAST 100 (tf2_ros's own broadcaster depth; a KEEP_LAST writer never
// blocks, it overwrites the oldest unacknowledged sample).
inline DdsQos tf_qos() {
  DdsQos q;
  dds_qset_reliability(q.get(), DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_durability(q.get(), DDS_DURABILITY_VOLATILE);
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, 100);
  return q;
}

}  // namespace osteon::detail
