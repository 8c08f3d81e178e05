// The DDS output (dds.hpp): one thread that takes each cycle's snapshot from its own triple
// buffer and writes osteon/skeleton and rt/tf; the description and rt/tf_static at start.
#include <osteon/dds/dds.hpp>

#include "dds_util.hpp"

#include <osteon/outputs/output.hpp>
#include <osteon/rt_core/clock.hpp>

#include <dds/dds.h>
#include <fmt/format.h>

#include "Skeleton.h"
#include "tf2_msgs/msg/dds_/TFMessage_.h"

#include <glm/gtc/quaternion.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <ctime>
#include <pthread.h>
#include <sched.h>
#include <system_error>
#include <thread>
#include <vector>

namespace osteon {

DdsOptions dds_options(const DdsFlags& f, const std::string& default_id, double loop_rate_hz, int loop_priority) {
  DdsOptions o;
  o.priority = loop_priority > 10 ? loop_priority - 10 : 0;
  o.domain = f.domain.value_or(0);
  o.partition = f.partition;
  o.mannequin_id = f.mannequin_id.empty() ? default_id : f.mannequin_id;
  if (!f.world_frame.empty()) o.world_frame = f.world_frame;
  o.rate_hz = f.rate_hz;
  if (f.liveliness_ms > 0) o.liveliness_ms = f.liveliness_ms;
  o.loop_rate_hz = loop_rate_hz;
  return o;
}

namespace {

using TransformStamped = geometry_msgs_msg_dds__TransformStamped_;

void set_stamp(TransformStamped& t, std::int64_t wall_ns) noexcept {
  const std::int64_t sec = wall_ns >= 0 ? wall_ns / 1'000'000'000 : (wall_ns - 999'999'999) / 1'000'000'000;
  t.header_.stamp_.sec_ = static_cast<std::int32_t>(sec);
  t.header_.stamp_.nanosec_ = static_cast<std::uint32_t>(wall_ns - sec * 1'000'000'000);
}

void set_transform(TransformStamped& t, const glm::dvec3& p, const glm::dquat& q) noexcept {
  t.transform_.translation_ = {p.x, p.y, p.z};
  t.transform_.rotation_ = {q.x, q.y, q.z, q.w};  // ROS order: x, y, z, w
}

}  // namespace

struct DdsOutput::Impl {
  DdsOptions options;
  const SkeletonModel& model;
  SnapshotChannel& reader;
  detail::DdsEntity participant;
  dds_entity_t skeleton_writer = 0, description_writer = 0, tf_writer = 0, tf_static_writer = 0;
  dds_instance_handle_t skeleton_instance = 0;
  // Samples filled in place each cycle (the strings and buffers are ours, allocated once).
  osteon_msg_Skeleton skeleton{};
  std::vector<osteon_msg_BonePose> bone_poses;
  std::vector<double> dofs;
  tf2_msgs_msg_dds__TFMessage_ tf{};
  std::vector<TransformStamped> transforms;
  std::vector<std::string> parent_frames;  // frame_id of each bone's transform
  RateDecimator decimator;
  std::int64_t period_ns;
  std::uint64_t last_seq = 0;
  std::atomic<std::uint64_t> published{0}, skipped{0}, decimated{0}, write_errors{0}, deadlines_missed{0};
  std::atomic<std::int64_t> cpu_ns{0}, wall_ns{0};
  std::atomic<bool> stopping{false}, started{false};
  std::string warning;  // written by the thread before `started`
  std::thread worker;

  Impl(DdsOptions o, const SkeletonModel& m, SnapshotChannel& r)
      : options(std::move(o)),
        model(m),
        reader(r),
        decimator(options.rate_hz),
        period_ns(std::llround(1e9 / (options.loop_rate_hz > 0 ? options.loop_rate_hz : 1000.0))) {}

  double publish_rate() const noexcept {
    return options.rate_hz > 0 && options.rate_hz < options.loop_rate_hz ? options.rate_hz : options.loop_rate_hz;
  }

  Result<void> open();
  void write(const CycleSnapshot& s) noexcept;
  void run() noexcept;
};

Result<void> DdsOutput::Impl::open() {
  const std::string where = fmt::format("dds output (domain {}, id {})", options.domain, options.mannequin_id);
  const std::size_t n = model.bone_count;
  if (options.mannequin_id.empty() || options.mannequin_id.size() >= sizeof skeleton.mannequin_id)
    return fail(ErrorKind::invalid, where + ": the mannequin id must have 1..63 bytes");
  const dds_entity_t pp = dds_create_participant(options.domain, nullptr, nullptr);
  if (pp < 0) return fail(ErrorKind::io, where + ": cannot create the participant: " + dds_strretcode(pp));
  participant.reset(pp);
  const detail::DdsQos pub_qos;
  if (!options.partition.empty()) dds_qset_partition1(pub_qos.get(), options.partition.c_str());
  const dds_entity_t pub = dds_create_publisher(pp, pub_qos.get(), nullptr);
  if (pub < 0) return fail(ErrorKind::io, where + ": cannot create the publisher: " + dds_strretcode(pub));

  const double rate = publish_rate();
  auto writer = [&](const dds_topic_descriptor_t* desc, const char* name, const detail::DdsQos& qos) -> Result<dds_entity_t> {
    const dds_entity_t topic = dds_create_topic(pp, desc, name, qos.get(), nullptr);
    if (topic < 0) return fail(ErrorKind::io, fmt::format("{}: topic {}: {}", where, name, dds_strretcode(topic)));
    const dds_entity_t w = dds_create_writer(pub, topic, qos.get(), nullptr);
    if (w < 0) return fail(ErrorKind::io, fmt::format("{}: writer of {}: {}", where, name, dds_strretcode(w)));
    return w;
  };
  auto w1 = writer(&osteon_msg_Skeleton_desc, kDdsSkeletonTopic, detail::skeleton_qos(rate, options.liveliness_ms));
  if (!w1) return std::unexpected(w1.error());
  skeleton_writer = *w1;
  auto w2 = writer(&osteon_msg_Description_desc, kDdsDescriptionTopic, detail::latched_qos());
  if (!w2) return std::unexpected(w2.error());
  description_writer = *w2;
  auto w3 = writer(&tf2_msgs_msg_dds__TFMessage__desc, kDdsTfTopic, detail::tf_qos());
  if (!w3) return std::unexpected(w3.error());
  tf_writer = *w3;
  auto w4 = writer(&tf2_msgs_msg_dds__TFMessage__desc, kDdsTfStaticTopic, detail::latched_qos());
  if (!w4) return std::unexpected(w4.error());
  tf_static_writer = *w4;

  // The samples: every buffer and string allocated here, once.
  std::memcpy(skeleton.mannequin_id, options.mannequin_id.c_str(), options.mannequin_id.size() + 1);
  skeleton.rate_hz = rate;
  bone_poses.assign(n, {});
  dofs.assign(model.dof_count, 0.0);
  skeleton.bones = {static_cast<std::uint32_t>(n), static_cast<std::uint32_t>(n), bone_poses.data(), false};
  skeleton.dof = {static_cast<std::uint32_t>(dofs.size()), static_cast<std::uint32_t>(dofs.size()), dofs.data(), false};
  if (const dds_return_t rc = dds_register_instance(skeleton_writer, &skeleton_instance, &skeleton); rc < 0)
    return fail(ErrorKind::io, where + ": cannot register the instance: " + dds_strretcode(rc));
  parent_frames.resize(n);
  transforms.assign(n, {});
  for (std::size_t b = 0; b < n; ++b) {
    const int p = model.parent[b];
    parent_frames[b] = p < 0 ? options.world_frame : model.bone_names[static_cast<std::size_t>(p)];
    transforms[b].header_.frame_id_ = parent_frames[b].data();
    transforms[b].child_frame_id_ = const_cast<char*>(model.bone_names[b].c_str());  // NOLINT: read only by dds_write
  }
  tf.transforms_ = {static_cast<std::uint32_t>(n), static_cast<std::uint32_t>(n), transforms.data(), false};

  // The description and tf_static (the rest transforms), once: transient-local keeps them for late joiners.
  std::vector<osteon_msg_BoneInfo> infos(n);
  for (std::size_t b = 0; b < n; ++b) {
    const glm::dvec3& p = model.rest_local_position[b];
    const glm::dquat& q = model.rest_local_rotation[b];
    infos[b].name = const_cast<char*>(model.bone_names[b].c_str());  // NOLINT: read only by dds_write
    infos[b].parent = model.parent[b];
    infos[b].rest_position[0] = p.x;
    infos[b].rest_position[1] = p.y;
    infos[b].rest_position[2] = p.z;
    infos[b].rest_orientation[0] = q.w;
    infos[b].rest_orientation[1] = q.x;
    infos[b].rest_orientation[2] = q.y;
    infos[b].rest_orientation[3] = q.z;
  }
  std::vector<std::string> dof_names;
  for (std::size_t j = 0; j < model.joint_count; ++j)
    for (std::size_t k = 0; k < model.joints[j].dofs; ++k)
      dof_names.push_back(fmt::format("{}.{}", model.bone_names[model.joints[j].bone], k));
  std::vector<char*> dof_ptrs;
  dof_ptrs.reserve(dof_names.size());
  for (auto& s : dof_names) dof_ptrs.push_back(s.data());
  osteon_msg_Description d{};
  std::memcpy(d.mannequin_id, skeleton.mannequin_id, sizeof d.mannequin_id);
  std::string world = options.world_frame;
  d.world_frame = world.data();
  d.rate_hz = rate;
  d.bones = {static_cast<std::uint32_t>(n), static_cast<std::uint32_t>(n), infos.data(), false};
  d.dof_names = {static_cast<std::uint32_t>(dof_ptrs.size()), static_cast<std::uint32_t>(dof_ptrs.size()), dof_ptrs.data(), false};
  if (const dds_return_t rc = dds_write(description_writer, &d); rc < 0)
    return fail(ErrorKind::io, where + ": cannot write the description: " + dds_strretcode(rc));
  std::vector<TransformStamped> rest(transforms);
  const std::int64_t now = realtime_ns();
  for (std::size_t b = 0; b < n; ++b) {
    set_stamp(rest[b], now);
    set_transform(rest[b], model.rest_local_position[b], model.rest_local_rotation[b]);
  }
  tf2_msgs_msg_dds__TFMessage_ st{};
  st.transforms_ = {static_cast<std::uint32_t>(n), static_cast<std::uint32_t>(n), rest.data(), false};
  if (const dds_return_t rc = dds_write(tf_static_writer, &st); rc < 0)
    return fail(ErrorKind::io, where + ": cannot write tf_static: " + dds_strretcode(rc));
  return {};
}

// Output thread: one cycle's samples.
void DdsOutput::Impl::write(const CycleSnapshot& s) noexcept {
  const std::size_t n = std::min<std::size_t>(s.bone_count, bone_poses.size());
  skeleton.seq = s.seq;
  skeleton.t_ns = s.t_ns;
  skeleton.wall_ns = s.wall_ns;
  dds_offered_deadline_missed_status_t dl{};
  if (dds_get_offered_deadline_missed_status(skeleton_writer, &dl) == DDS_RETCODE_OK && dl.total_count_change > 0)
    deadlines_missed.fetch_add(static_cast<std::uint64_t>(dl.total_count_change), std::memory_order_relaxed);
  skeleton.deadlines_missed = static_cast<std::uint32_t>(deadlines_missed.load(std::memory_order_relaxed));
  skeleton.skipped = static_cast<std::uint32_t>(skipped.load(std::memory_order_relaxed));
  for (std::size_t b = 0; b < n; ++b) {
    const BoneSample& bs = s.bones[b];
    osteon_msg_BonePose& o = bone_poses[b];
    std::copy(bs.position.begin(), bs.position.end(), o.position);
    std::copy(bs.orientation.begin(), bs.orientation.end(), o.orientation);
    o.flags = bs.flags;
  }
  skeleton.bones._length = static_cast<std::uint32_t>(n);
  const std::size_t nd = std::min<std::size_t>(s.dof_count, dofs.size());
  std::copy_n(s.dof.begin(), nd, dofs.begin());
  skeleton.dof._length = static_cast<std::uint32_t>(nd);
  bool ok = dds_write(skeleton_writer, &skeleton) >= 0;
  // rt/tf: each bone in its parent (q_local = q_parent^-1 q, p_local = q_parent^-1 (p - p_parent)).
  for (std::size_t b = 0; b < n; ++b) {
    const auto& c = s.bones[b];
    const glm::dquat q(c.orientation[0], c.orientation[1], c.orientation[2], c.orientation[3]);
    const glm::dvec3 p(c.position[0], c.position[1], c.position[2]);
    const int parent = model.parent[b];
    TransformStamped& t = transforms[b];
    set_stamp(t, s.wall_ns);
    if (parent < 0) {
      set_transform(t, p, q);
    } else {
      const auto& pb = s.bones[static_cast<std::size_t>(parent)];
      const glm::dquat qp_inv =
          glm::conjugate(glm::dquat(pb.orientation[0], pb.orientation[1], pb.orientation[2], pb.orientation[3]));
      const glm::dvec3 pp(pb.position[0], pb.position[1], pb.position[2]);
      set_transform(t, qp_inv * (p - pp), glm::normalize(qp_inv * q));
    }
  }
  tf.transforms_._length = static_cast<std::uint32_t>(n);
  ok = dds_write(tf_writer, &tf) >= 0 && ok;
  if (ok)
    published.fetch_add(1, std::memory_order_relaxed);
  else
    write_errors.fetch_add(1, std::memory_order_relaxed);
}

// Wakes shortly after each cycle (the snapshot's wake time + one period + a margin for the
// cycle's own work), takes the newest snapshot and writes it; polls every 50 us while the next
// one is late, every 1 ms once the loop has stopped producing.
void DdsOutput::Impl::run() noexcept {
  const std::int64_t wall0 = monotonic_ns();
  if (options.priority > 0) {
    sched_param sp{};
    sp.sched_priority = options.priority;
    if (const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp); rc != 0)
      warning = fmt::format("dds output: SCHED_FIFO priority {} refused ({}): its thread runs at normal priority",
                            options.priority, std::strerror(rc));
  }
  started.store(true, std::memory_order_release);
  constexpr std::int64_t kMarginNs = 60'000, kPollNs = 50'000;
  int misses = 0;
  for (;;) {
    const bool stop = stopping.load(std::memory_order_acquire);
    if (reader.take()) {
      misses = 0;
      const CycleSnapshot& s = reader.front();
      if (s.seq > last_seq) {
        // (seq counts from 1: cycles before the first snapshot taken are skipped too)
        if (s.seq > last_seq + 1) skipped.fetch_add(s.seq - last_seq - 1, std::memory_order_relaxed);
        last_seq = s.seq;
        if (decimator.accept(s.t_ns))
          write(s);
        else
          decimated.fetch_add(1, std::memory_order_relaxed);
      }
      if (stop) break;
      timespec ts{};
      const std::int64_t due = std::max(s.t_ns + period_ns + kMarginNs, monotonic_ns());
      ts.tv_sec = static_cast<time_t>(due / 1'000'000'000);
      ts.tv_nsec = static_cast<long>(due % 1'000'000'000);
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
      continue;
    }
    if (stop) break;
    ++misses;
    std::this_thread::sleep_for(std::chrono::nanoseconds(misses > 200 ? 1'000'000 : kPollNs));
  }
  timespec cpu{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &cpu);
  cpu_ns.store(cpu.tv_sec * 1'000'000'000 + cpu.tv_nsec, std::memory_order_relaxed);
  wall_ns.store(monotonic_ns() - wall0, std::memory_order_relaxed);
}

Result<std::unique_ptr<DdsOutput>> DdsOutput::create(DdsOptions options, const SkeletonModel& model,
                                                     SnapshotChannel& reader) {
  auto impl = std::make_unique<Impl>(std::move(options), model, reader);
  if (auto ok = impl->open(); !ok) return std::unexpected(ok.error());
  return std::unique_ptr<DdsOutput>(new DdsOutput(std::move(impl)));
}

DdsOutput::DdsOutput(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

DdsOutput::~DdsOutput() { stop(); }

Result<void> DdsOutput::start() {
  if (impl_->worker.joinable()) return {};
  try {
    impl_->worker = std::thread([this] { impl_->run(); });
    while (!impl_->started.load(std::memory_order_acquire)) std::this_thread::sleep_for(std::chrono::microseconds(100));
  } catch (const std::system_error& e) {
    return fail(ErrorKind::io, std::string("dds output: cannot start its thread: ") + e.what());
  }
  return {};
}

void DdsOutput::stop() noexcept {
  if (impl_->worker.joinable()) {
    impl_->stopping.store(true, std::memory_order_release);
    impl_->worker.join();
  }
  if (impl_->participant) {
    // Reliable readers get what was written (at most 1 s), then the participant goes.
    dds_wait_for_acks(impl_->tf_writer, DDS_SECS(1));
    impl_->participant.reset();
  }
}

DdsCounters DdsOutput::counters() const noexcept {
  constexpr auto kRelaxed = std::memory_order_relaxed;
  return {impl_->published.load(kRelaxed),    impl_->skipped.load(kRelaxed),
          impl_->decimated.load(kRelaxed),    impl_->write_errors.load(kRelaxed),
          impl_->deadlines_missed.load(kRelaxed), impl_->cpu_ns.load(kRelaxed),
          impl_->wall_ns.load(kRelaxed)};
}

const DdsOptions& DdsOutput::options() const noexcept { return impl_->options; }

std::string DdsOutput::warning() const { return impl_->started.load(std::memory_order_acquire) ? impl_->warning : std::string(); }

}  // namespace osteon
