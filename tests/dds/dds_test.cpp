// The DDS output end to end (labels dds, host; the dev build only). Each test process first
// enters a network namespace of its own with only `lo` up (main() below; CI runs as root) and
// uses the loopback-only Cyclone configuration (tests/dds/cyclone-lo.xml): no packet reaches any
// interface of the host. osteon runs as its own process (`osteon demo --dds`); rt/tf and
// rt/tf_static are read by tf_probe (C, ROS 2's IDL only, no osteon header).
#include "Skeleton.h"  // osteon's own topics (the description and skeleton tests)

#include <dds/dds.h>
#include <gtest/gtest.h>

#include <fcntl.h>
#include <net/if.h>
#include <sched.h>
#include <signal.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

namespace fs = std::filesystem;

// The built-in model's 13 bones, written out (not taken from osteon).
const std::vector<std::string> kBones = {"hips",        "lower_spine", "chest",     "shoulder_l", "shoulder_r",
                                         "upper_arm_l", "upper_arm_r", "forearm_l", "forearm_r",  "thigh_l",
                                         "thigh_r",     "shin_l",      "shin_r"};

struct TempDir {
  fs::path path;
  TempDir() {
    char t[] = "/tmp/osteon-dds-XXXXXX";
    path = ::mkdtemp(t);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A child process with stdout / stderr in files.
struct Proc {
  pid_t pid = -1;
  fs::path out, err;
  Proc(std::vector<std::string> argv, const fs::path& dir, const std::string& name) : out(dir / (name + ".out")), err(dir / (name + ".err")) {
    pid = ::fork();
    if (pid == 0) {
      const int o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(o, 1);
      ::dup2(e, 2);
      std::vector<char*> a;
      for (auto& s : argv) a.push_back(s.data());
      a.push_back(nullptr);
      ::execv(a[0], a.data());
      ::_exit(127);
    }
  }
  Proc(const Proc&) = delete;
  Proc& operator=(const Proc&) = delete;
  ~Proc() {
    if (pid > 0) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, nullptr, 0);
    }
  }
  // Exit status, or -1 after `seconds` (then killed).
  int wait(double seconds) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < until) {
      int st = 0;
      if (::waitpid(pid, &st, WNOHANG) == pid) {
        pid = -1;
        return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return -1;
  }
  void kill9() {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
    pid = -1;
  }
  bool wait_for_output(const std::string& what, double seconds) const {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < until) {
      if (slurp(out).find(what) != std::string::npos) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }
};

std::vector<std::string> demo(const std::string& seconds, std::vector<std::string> more = {}) {
  std::vector<std::string> a = {OSTEON_EXE, "demo", "--seconds", seconds, "--dds", "-q"};
  a.insert(a.end(), more.begin(), more.end());
  return a;
}

struct Tf {
  std::int64_t stamp_ns = 0;
  std::string frame, child;
  double t[3]{}, q[4]{};  // q: x, y, z, w
};
struct TfSample {
  std::int64_t recv_ns = 0;
  std::vector<Tf> tfs;
};

std::vector<TfSample> read_probe(const fs::path& p) {
  std::vector<TfSample> out;
  std::ifstream in(p);
  std::string kind;
  while (in >> kind) {
    if (kind == "S") {
      TfSample s;
      std::size_t n = 0;
      in >> s.recv_ns >> n;
      out.push_back(std::move(s));
    } else {
      Tf t;
      std::int64_t sec = 0, nsec = 0;
      in >> sec >> nsec >> t.frame >> t.child >> t.t[0] >> t.t[1] >> t.t[2] >> t.q[0] >> t.q[1] >> t.q[2] >> t.q[3];
      t.stamp_ns = sec * 1'000'000'000 + nsec;
      if (!out.empty()) out.back().tfs.push_back(std::move(t));
    }
  }
  return out;
}

// "osteon: output dds: N published, ..." of osteon's summary.
long published_of(const std::string& err) {
  const auto at = err.find("output dds: ");
  return at == std::string::npos ? -1 : std::atol(err.c_str() + at + 12);
}

TEST(Dds, DemoTfReachesAReliableRos2SubscriberEveryBoneRigidAndMoving) {
  TempDir dir;
  Proc probe({TF_PROBE, "rt/tf", "20", "1.5", (dir.path / "tf.txt").string()}, dir.path, "probe");
  ASSERT_TRUE(probe.wait_for_output("ready", 10)) << slurp(probe.err);
  Proc d(demo("3"), dir.path, "demo");
  ASSERT_EQ(d.wait(30), 0) << slurp(d.err);
  ASSERT_EQ(probe.wait(30), 0) << slurp(probe.err);
  const std::string err = slurp(d.err);
  const long published = published_of(err);
  ASSERT_GT(published, 0) << err;
  const auto samples = read_probe(dir.path / "tf.txt");
  std::printf("osteon published %ld TFMessages in 3000 cycles; the subscriber received %zu\n", published, samples.size());
  // About one TFMessage per cycle (3000 cycles; the output thread may miss a few on a loaded
  // machine, counted as skipped), and every published one received but those written before
  // the probe's reader was matched (discovery: tens of ms).
  EXPECT_GE(published, 2400) << err;
  EXPECT_LE(static_cast<long>(samples.size()), published);
  EXPECT_GE(static_cast<long>(samples.size()), published - 200) << err;
  ASSERT_GT(samples.size(), 100u);
  const std::set<std::string> names(kBones.begin(), kBones.end());
  std::map<std::string, std::array<double, 3>> first_t;
  std::map<std::string, std::array<double, 4>> first_q;
  double max_turn = 0.0;
  std::int64_t last_stamp = 0;
  std::size_t k = 0;
  for (const auto& s : samples) {
    ASSERT_EQ(s.tfs.size(), kBones.size()) << "sample " << k;
    std::set<std::string> children;
    for (const auto& t : s.tfs) {
      children.insert(t.child);
      EXPECT_TRUE(t.frame == "world" || names.count(t.frame) == 1) << t.frame;
      EXPECT_EQ(t.frame == "world", t.child == "hips") << t.child << " in " << t.frame;
      EXPECT_EQ(t.stamp_ns, s.tfs[0].stamp_ns);  // one cycle's stamp
      const double norm = std::sqrt(t.q[0] * t.q[0] + t.q[1] * t.q[1] + t.q[2] * t.q[2] + t.q[3] * t.q[3]);
      EXPECT_NEAR(norm, 1.0, 1e-9) << t.child;
      const auto [it, fresh] = first_t.try_emplace(t.child, std::array<double, 3>{t.t[0], t.t[1], t.t[2]});
      first_q.try_emplace(t.child, std::array<double, 4>{t.q[0], t.q[1], t.q[2], t.q[3]});
      if (t.child != "hips") {  // rigid: a child's origin never moves in its parent's frame
        for (int i = 0; i < 3; ++i) EXPECT_NEAR(t.t[i], it->second[static_cast<std::size_t>(i)], 1e-9) << t.child;
      }
      const auto& q0 = first_q[t.child];
      const double dot = std::abs(q0[0] * t.q[0] + q0[1] * t.q[1] + q0[2] * t.q[2] + q0[3] * t.q[3]);
      max_turn = std::max(max_turn, 2.0 * std::acos(std::min(1.0, dot)));
    }
    EXPECT_EQ(children, names) << "sample " << k;
    EXPECT_GT(s.tfs[0].stamp_ns, last_stamp) << "sample " << k;  // in order, none twice
    last_stamp = s.tfs[0].stamp_ns;
    ++k;
  }
  EXPECT_GT(max_turn, 0.2) << "the walking gait turns the joints";  // moving
  const auto span = samples.back().tfs[0].stamp_ns - samples.front().tfs[0].stamp_ns;
  EXPECT_NEAR(static_cast<double>(span) * 1e-9, 3.0, 0.35);
}

TEST(Dds, TfStaticReachesALateJoiner) {
  TempDir dir;
  Proc d(demo("4"), dir.path, "demo");
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  const auto joined = std::chrono::system_clock::now();
  Proc probe({TF_PROBE, "rt/tf_static", "2", "1", (dir.path / "static.txt").string()}, dir.path, "probe");
  ASSERT_EQ(probe.wait(20), 0) << slurp(probe.err);
  ASSERT_EQ(d.wait(20), 0) << slurp(d.err);
  const auto samples = read_probe(dir.path / "static.txt");
  ASSERT_EQ(samples.size(), 1u) << "transient-local, KEEP_LAST 1: the one rest sample";
  ASSERT_EQ(samples[0].tfs.size(), kBones.size());
  const std::int64_t joined_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(joined.time_since_epoch()).count();
  for (const auto& t : samples[0].tfs) {
    EXPECT_LT(t.stamp_ns, joined_ns) << "written before the late joiner started";
    const double norm = std::sqrt(t.q[0] * t.q[0] + t.q[1] * t.q[1] + t.q[2] * t.q[2] + t.q[3] * t.q[3]);
    EXPECT_NEAR(norm, 1.0, 1e-9);
  }
  EXPECT_EQ(samples[0].tfs[0].child, "hips");
  EXPECT_EQ(samples[0].tfs[0].frame, "world");
}

// A reader of osteon's own topics in this process (another participant than the publisher's).
struct OsteonReader {
  dds_entity_t pp = 0, reader = 0;
  OsteonReader(const dds_topic_descriptor_t* desc, const char* name, bool latched, const char* partition = nullptr) {
    pp = dds_create_participant(DDS_DOMAIN_DEFAULT, nullptr, nullptr);
    dds_qos_t* q = dds_create_qos();
    dds_qset_reliability(q, latched ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT, DDS_MSECS(100));
    if (latched) dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, latched ? 1 : 64);
    dds_qos_t* sq = dds_create_qos();
    if (partition != nullptr) dds_qset_partition1(sq, partition);
    const dds_entity_t sub = dds_create_subscriber(pp, sq, nullptr);
    const dds_entity_t topic = dds_create_topic(pp, desc, name, q, nullptr);
    reader = dds_create_reader(sub, topic, q, nullptr);
    dds_delete_qos(q);
    dds_delete_qos(sq);
  }
  ~OsteonReader() { dds_delete(pp); }
  OsteonReader(const OsteonReader&) = delete;
  OsteonReader& operator=(const OsteonReader&) = delete;
};

TEST(Dds, DescriptionReachesALateJoiner) {
  TempDir dir;
  Proc d(demo("4", {"--dds-id", "bed-3"}), dir.path, "demo");
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  OsteonReader r(&osteon_msg_Description_desc, "osteon/description", true);
  ASSERT_GT(r.reader, 0);
  void* samples[4] = {};
  dds_sample_info_t infos[4];
  int got = 0;
  for (int i = 0; i < 300 && got == 0; ++i) {
    const dds_return_t n = dds_take(r.reader, samples, infos, 4, 4);
    for (int k = 0; k < n; ++k) {
      if (!infos[k].valid_data) continue;
      ++got;
      const auto* m = static_cast<const osteon_msg_Description*>(samples[k]);
      EXPECT_STREQ(m->mannequin_id, "bed-3");
      EXPECT_STREQ(m->world_frame, "world");
      ASSERT_EQ(m->bones._length, kBones.size());
      std::set<std::string> names;
      for (std::uint32_t b = 0; b < m->bones._length; ++b) {
        const auto& bi = m->bones._buffer[b];
        names.insert(bi.name);
        EXPECT_LT(bi.parent, static_cast<int>(b)) << "parent before child";
        EXPECT_EQ(bi.parent < 0, std::string(bi.name) == "hips");
        const double* q = bi.rest_orientation;
        EXPECT_NEAR(std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]), 1.0, 1e-9);
      }
      EXPECT_EQ(names, std::set<std::string>(kBones.begin(), kBones.end()));
      EXPECT_GT(m->dof_names._length, 0u);
    }
    if (n > 0) dds_return_loan(r.reader, samples, n);
    if (got == 0) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(got, 1);
  ASSERT_EQ(d.wait(20), 0) << slurp(d.err);
}

// Two demos with different ids on one domain (and a third in another partition): every sample
// of osteon/skeleton belongs to one mannequin, each one's cycle numbers only go up.
TEST(Dds, TwoDemosWithDifferentIdsStayApartAndPartitionsSeparateRooms) {
  TempDir dir;
  OsteonReader r(&osteon_msg_Skeleton_desc, "osteon/skeleton", false);
  OsteonReader room2(&osteon_msg_Skeleton_desc, "osteon/skeleton", false, "room2");
  Proc a(demo("3", {"--dds-id", "alpha"}), dir.path, "a");
  Proc b(demo("3", {"--dds-id", "beta"}), dir.path, "b");
  Proc c(demo("3", {"--dds-id", "gamma", "--dds-partition", "room2"}), dir.path, "c");
  std::map<std::string, std::vector<std::uint64_t>> seqs, seqs2;
  void* samples[64] = {};
  dds_sample_info_t infos[64];
  const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(2500);
  while (std::chrono::steady_clock::now() < until) {
    for (auto [reader, into] : {std::pair{r.reader, &seqs}, std::pair{room2.reader, &seqs2}}) {
      const dds_return_t n = dds_take(reader, samples, infos, 64, 64);
      for (int k = 0; k < n; ++k) {
        if (!infos[k].valid_data) continue;
        const auto* s = static_cast<const osteon_msg_Skeleton*>(samples[k]);
        (*into)[s->mannequin_id].push_back(s->seq);
        EXPECT_EQ(s->bones._length, kBones.size());
      }
      if (n > 0) dds_return_loan(reader, samples, n);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  EXPECT_EQ(a.wait(20), 0);
  EXPECT_EQ(b.wait(20), 0);
  EXPECT_EQ(c.wait(20), 0);
  ASSERT_EQ(seqs.size(), 2u) << "the default partition: alpha and beta, not gamma";
  ASSERT_EQ(seqs2.size(), 1u);
  EXPECT_EQ(seqs2.begin()->first, "gamma");
  for (auto& [id, v] : seqs) {
    EXPECT_TRUE(id == "alpha" || id == "beta") << id;
    EXPECT_GT(v.size(), 100u) << id;
    for (std::size_t i = 1; i < v.size(); ++i) ASSERT_GT(v[i], v[i - 1]) << id << " sample " << i;
  }
}

// osteon watch sees both demos, then one killed (SIGKILL: no goodbye) through liveliness.
TEST(Dds, WatchListsTwoDemosAndNoticesOneKilled) {
  TempDir dir;
  Proc left(demo("8", {"--dds-id", "left"}), dir.path, "left");
  Proc right(demo("8", {"--dds-id", "right"}), dir.path, "right");
  Proc w({OSTEON_EXE, "watch", "--seconds", "4.5", "--json"}, dir.path, "watch");
  std::this_thread::sleep_for(std::chrono::milliseconds(2000));
  right.kill9();
  const auto killed = std::chrono::steady_clock::now();
  ASSERT_EQ(w.wait(20), 0) << slurp(w.err);
  (void)killed;
  // Refreshes: JSON lines {refresh, t_s, id, rate_hz, latency_ms, stale, clamped, deadlines_missed, alive}.
  std::istringstream in(slurp(w.out));
  std::string line;
  std::map<std::string, std::vector<std::pair<double, bool>>> alive;  // id -> (t_s, alive)
  std::map<std::string, double> rate_before;
  while (std::getline(in, line)) {
    auto field = [&](const std::string& k) {
      const auto at = line.find("\"" + k + "\":");
      return at == std::string::npos ? std::string() : line.substr(at + k.size() + 3, line.find_first_of(",}", at + k.size() + 3) - at - k.size() - 3);
    };
    for (const char* k : {"id", "rate_hz", "latency_ms", "stale", "clamped", "deadlines_missed", "alive"})
      ASSERT_FALSE(field(k).empty()) << k << " in " << line;
    std::string id = field("id");
    id = id.substr(1, id.size() - 2);
    const double t = std::atof(field("t_s").c_str());
    alive[id].emplace_back(t, field("alive") == "true");
    if (t > 1.0 && t < 1.9) rate_before[id] = std::atof(field("rate_hz").c_str());
  }
  ASSERT_EQ(alive.size(), 2u) << slurp(w.out);
  for (const char* id : {"left", "right"}) {
    EXPECT_GT(rate_before[id], 500.0) << id << ": about 1 kHz while both run";
    ASSERT_FALSE(alive[id].empty());
  }
  // Before the kill both alive; at the end (over 2 s later, the lease is 500 ms) right is not.
  for (const auto& [id, v] : alive)
    for (const auto& [t, ok] : v)
      if (t < 1.9) {
        EXPECT_TRUE(ok) << id << " at " << t;
      }
  EXPECT_TRUE(alive["left"].back().second);
  EXPECT_FALSE(alive["right"].back().second) << slurp(w.out);
}

}  // namespace

// Each test process: its own network namespace, only lo up, the loopback-only Cyclone config.
int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  if (::unshare(CLONE_NEWNET) != 0) {
    std::fprintf(stderr, "dds tests: unshare(CLONE_NEWNET) failed (%s): they need root (CI runs as root)\n",
                 std::strerror(errno));
    return 1;
  }
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  ifreq ifr{};
  std::strncpy(ifr.ifr_name, "lo", IFNAMSIZ - 1);
  if (fd < 0 || ::ioctl(fd, SIOCGIFFLAGS, &ifr) != 0) return 1;
  ifr.ifr_flags = static_cast<short>(ifr.ifr_flags | IFF_UP);
  if (::ioctl(fd, SIOCSIFFLAGS, &ifr) != 0) return 1;
  ::close(fd);
  ::setenv("CYCLONEDDS_URI", "file://" OSTEON_SOURCE_DIR "/tests/dds/cyclone-lo.xml", 1);
  return RUN_ALL_TESTS();
}
