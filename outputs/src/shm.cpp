// Shared-memory output: the seqlock writer of osteon_client.h's segment (see shm.hpp for why
// publish() writes directly).
#include <osteon/outputs/shm.hpp>

#include <osteon_client.h>

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstring>
#include <utility>

namespace osteon {
namespace {

static_assert(sizeof(osteon_bone_pose) == 64);
static_assert(sizeof(osteon_pose) == 40 + 64 * OSTEON_MAX_BONES);
static_assert(sizeof(osteon_pose) % 4 == 0);
static_assert(OSTEON_MAX_BONES == kMaxBones);
static_assert(std::atomic_ref<std::uint32_t>::is_always_lock_free);

bool valid_name(std::string_view n) {
  if (n.empty() || n.size() > 200) return false;
  for (const char c : n)
    if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-' ||
          c == '.'))
      return false;
  return true;
}

// The mapping of the segment, owned: unmapped by its destructor only. ShmOutput holds one from
// start() until it is destroyed, so whatever may still be inside publish() (a cycle racing
// stop()) writes to mapped memory: the unmap is tied to the object's lifetime, which its owner
// (the output set, then the pipeline) ends only after the real-time thread was joined.
class Mapping {
 public:
  Mapping() = default;
  Mapping(void* p, std::size_t n) noexcept : p_(p), n_(n) {}
  Mapping(Mapping&& o) noexcept : p_(std::exchange(o.p_, nullptr)), n_(o.n_) {}
  Mapping& operator=(Mapping&& o) noexcept {
    if (this != &o) {
      reset();
      p_ = std::exchange(o.p_, nullptr);
      n_ = o.n_;
    }
    return *this;
  }
  Mapping(const Mapping&) = delete;
  Mapping& operator=(const Mapping&) = delete;
  ~Mapping() { reset(); }
  [[nodiscard]] void* get() const noexcept { return p_; }

 private:
  void reset() noexcept {
    if (p_ != nullptr) ::munmap(p_, n_);
    p_ = nullptr;
  }
  void* p_ = nullptr;
  std::size_t n_ = 0;
};

class ShmOutput final : public Output {
 public:
  ShmOutput(ShmOptions o, std::vector<std::string> names)
      : Output(std::move(names)), options_(std::move(o)), decimator_(options_.rate_hz),
        path_("/osteon-" + options_.name) {
    words_ = static_cast<std::uint32_t>((offsetof(osteon_pose, bones) + bone_names().size() * sizeof(osteon_bone_pose)) / 4);
  }
  ~ShmOutput() override { stop(); }

  std::string_view kind() const noexcept override { return "shm"; }

  Result<void> start() override {
    const std::string where = "shm output " + path_;
    if (stopped_) return fail(ErrorKind::invalid, where + ": stopped; a stopped shm output does not start again");
    if (seg_ != nullptr) return {};
    const int fd = ::shm_open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) return fail(ErrorKind::io, where + ": shm_open: " + std::strerror(errno));
    if (::ftruncate(fd, static_cast<off_t>(sizeof(osteon_shm_segment))) != 0) {
      const int e = errno;
      ::close(fd);
      return fail(ErrorKind::io, where + ": ftruncate: " + std::strerror(e));
    }
    void* p = ::mmap(nullptr, sizeof(osteon_shm_segment), PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    const int e = errno;
    ::close(fd);
    if (p == MAP_FAILED) return fail(ErrorKind::io, where + ": mmap: " + std::strerror(e));
    map_ = Mapping(p, sizeof(osteon_shm_segment));
    seg_ = static_cast<osteon_shm_segment*>(map_.get());
    // A segment left by an earlier run: invalidate it first, then rebuild.
    std::atomic_ref<std::uint32_t>(seg_->magic).store(0, std::memory_order_relaxed);
    std::atomic_ref<std::uint32_t>(seg_->sequence).store(0, std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_seq_cst);
    // Touch every page now (no page fault on the real-time thread later), and pin it.
    std::memset(seg_->bone_names, 0, sizeof seg_->bone_names);
    std::memset(seg_->reserved1, 0, sizeof seg_->reserved1);
    std::memset(seg_->pose_words, 0, sizeof seg_->pose_words);
    if (options_.lock_memory) (void)::mlock(seg_, sizeof(osteon_shm_segment));
    seg_->abi_version = OSTEON_CLIENT_ABI_VERSION;
    seg_->segment_size = sizeof(osteon_shm_segment);
    seg_->bone_count = static_cast<std::uint32_t>(bone_names().size());
    seg_->max_bones = OSTEON_MAX_BONES;
    seg_->name_size = OSTEON_BONE_NAME_SIZE;
    seg_->writer_pid = static_cast<std::uint32_t>(::getpid());
    seg_->reserved0 = 0;
    for (std::size_t i = 0; i < bone_names().size(); ++i)
      std::memcpy(seg_->bone_names[i], bone_names()[i].data(), bone_names()[i].size());
    std::atomic_ref<std::uint32_t>(seg_->magic).store(OSTEON_SHM_MAGIC, std::memory_order_release);
    started_.store(true, std::memory_order_release);
    return {};
  }

  // Stops publishing and unlinks the name (readers keep their mapping). The writer's mapping
  // stays until the output is destroyed (Mapping), so a publish() racing this call writes
  // into mapped memory that no new reader can find, and is counted as dropped after it.
  void stop() noexcept override {
    if (seg_ == nullptr || stopped_) return;
    stopped_ = true;
    started_.store(false, std::memory_order_release);
    if (options_.unlink_on_stop) ::shm_unlink(path_.c_str());
  }

  bool publish(const PoseFrame& frame) noexcept override {
    if (!decimator_.accept(frame.t_ns)) {
      decimated_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    if (!started_.load(std::memory_order_acquire)) {
      dropped_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    // The pose as the client sees it, built here (stack-free: a member), then stored word by
    // word with relaxed atomics inside the seqlock's odd window.
    osteon_pose& p = scratch_;
    p.seq = frame.seq;
    p.t_ns = frame.t_ns;
    p.t_ns_first = frame.t_ns_first;
    p.wall_ns_first = frame.wall_ns_first;
    const std::size_t n = bone_names().size();
    p.bone_count = static_cast<std::uint32_t>(n);
    p.reserved = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const PoseFrameBone& b = frame.bones[i];
      osteon_bone_pose& o = p.bones[i];
      std::memcpy(o.position, b.position.data(), sizeof o.position);
      std::memcpy(o.rotation, b.rotation.data(), sizeof o.rotation);
      o.flags = i < frame.bone_count ? b.flags : 0u;
      o.reserved = 0;
    }
    std::atomic_ref<std::uint32_t> seq(seg_->sequence);
    const std::uint32_t s = seq.load(std::memory_order_relaxed);
    std::uint32_t next = s + 2;
    if (next == 0) next = 2;  // 0 means "nothing written yet"
    seq.store(s + 1, std::memory_order_relaxed);  // odd: writing
    std::atomic_thread_fence(std::memory_order_release);
    const auto* src = reinterpret_cast<const unsigned char*>(&p);
    for (std::uint32_t i = 0; i < words_; ++i) {
      std::uint32_t w;
      std::memcpy(&w, src + std::size_t{4} * i, 4);
      std::atomic_ref<std::uint32_t>(seg_->pose_words[i]).store(w, std::memory_order_relaxed);
    }
    seq.store(next, std::memory_order_release);
    published_.fetch_add(1, std::memory_order_relaxed);
    return true;
  }

  OutputCounters counters() const noexcept override {
    constexpr auto kRelaxed = std::memory_order_relaxed;
    const std::uint64_t pub = published_.load(kRelaxed);
    return {pub, decimated_.load(kRelaxed), dropped_.load(kRelaxed), pub, 0, 0};
  }

 private:
  ShmOptions options_;
  RateDecimator decimator_;
  std::string path_;
  std::uint32_t words_ = 0;
  Mapping map_;                        // declared before seg_: seg_ points into it
  osteon_shm_segment* seg_ = nullptr;  // set once by start(), never reset
  bool stopped_ = false;               // load-time threads only (start / stop)
  osteon_pose scratch_{};
  std::atomic<bool> started_{false};
  std::atomic<std::uint64_t> published_{0};
  std::atomic<std::uint64_t> decimated_{0};
  std::atomic<std::uint64_t> dropped_{0};
};

}  // namespace

Result<std::unique_ptr<Output>> make_shm_output(ShmOptions options, std::vector<std::string> bone_names) {
  if (!valid_name(options.name))
    return fail(ErrorKind::invalid, "shm output: name '" + options.name +
                                        "' must be 1..200 letters, digits, '_', '-' or '.'");
  if (bone_names.size() > kMaxBones)
    return fail(ErrorKind::invalid, "shm output: more than " + std::to_string(kMaxBones) + " bones");
  for (const auto& n : bone_names)
    if (n.size() >= OSTEON_BONE_NAME_SIZE)
      return fail(ErrorKind::invalid, "shm output: bone name '" + n + "' is longer than " +
                                          std::to_string(OSTEON_BONE_NAME_SIZE - 1) + " bytes");
  return std::unique_ptr<Output>(std::make_unique<ShmOutput>(std::move(options), std::move(bone_names)));
}

}  // namespace osteon
