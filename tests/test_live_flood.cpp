// The live process under load, over real UDP multicast (ttl=0, this host
// only): every input channel at 10x its nominal rate with malformed,
// oversized and torn (a fragment never sent) messages mixed in. The process
// must stay up with flat memory and on-time status, and its counters must add
// up to what was sent: each stream message is accepted or shows as missed
// (the kernel's and LCM's drops leave utime gaps), each extra is rejected or
// lost, and a torn message never arrives at all. A second test jumps the
// streams' utime backwards and forwards and stops the process with SIGTERM
// in the middle of the flood: the final report must still come.
//
// R2D_FLOOD_SECONDS shortens the flood (default 60).
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <lcm/lcm.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <mutex>
#include <r2d/status_t.hpp>
#include <random>
#include <thread>
#include <vector>

#include "core/config.hpp"
#include "io/log_reader.hpp"
#include "io/message_decoder.hpp"
#include "support/scenario.hpp"
#include "support/subprocess.hpp"
#include "synth_log.hpp"

using r2d::test::Subprocess;
using Clock = std::chrono::steady_clock;

namespace {

int test_port() { return 20000 + static_cast<int>((::getpid() + 7919) % 20000); }

double flood_seconds() {
  const char* s = std::getenv("R2D_FLOOD_SECONDS");
  return s != nullptr ? std::atof(s) : 60.0;
}

long rss_kb(int pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string key;
  long v = -1;
  while (in >> key) {
    if (key == "VmRSS:") {
      in >> v;
      break;
    }
  }
  return v;
}

void put_be64(std::vector<uint8_t>* b, size_t at, int64_t v) {
  for (int i = 7; i >= 0; --i, v >>= 8) (*b)[at + static_cast<size_t>(i)] = static_cast<uint8_t>(v);
}

// Templates for each input stream, from a synthetic log of flat ground.
struct Templates {
  std::vector<std::vector<uint8_t>> depth, pose, chassis;
};

Templates load_templates(const r2d::Config& cfg, const std::string& dir) {
  r2d::SynthOptions o;
  o.duration_s = 1;
  o.png = true;
  const std::string log = dir + "/templates.log";
  r2d::write_synthetic_log(cfg, o, log, true);
  Templates t;
  r2d::LogReader in(log);
  r2d::LogEvent ev;
  while (in.next(&ev)) {
    std::vector<uint8_t> b(ev.data, ev.data + ev.size);
    if (cfg.channels.depth == ev.channel) t.depth.push_back(b);
    if (cfg.channels.pose == ev.channel) t.pose.push_back(b);
    if (cfg.channels.chassis == ev.channel) t.chassis.push_back(b);
  }
  return t;
}

// Sends one message as LCM fragments on a raw socket, leaving one out, so
// LCM never completes it: what a lost UDP fragment does.
class TornSender {
 public:
  explicit TornSender(int port) {
    fd_ = ::socket(AF_INET, SOCK_DGRAM, 0);
    unsigned char ttl = 0, loop = 1;
    ::setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof ttl);
    ::setsockopt(fd_, IPPROTO_IP, IP_MULTICAST_LOOP, &loop, sizeof loop);
    to_.sin_family = AF_INET;
    to_.sin_port = htons(static_cast<uint16_t>(port));
    ::inet_pton(AF_INET, "239.255.76.67", &to_.sin_addr);
  }
  ~TornSender() { ::close(fd_); }
  void send(const std::string& channel, const std::vector<uint8_t>& data, int skip) {
    constexpr size_t kFrag = 60000;
    const auto n = static_cast<uint16_t>((data.size() + kFrag - 1) / kFrag);
    ++seq_;
    for (uint16_t k = 0; k < n; ++k) {
      if (k == skip % n) continue;
      std::vector<uint8_t> p(20);
      auto be32 = [&](size_t at, uint32_t v) {
        for (int i = 3; i >= 0; --i, v >>= 8) p[at + static_cast<size_t>(i)] = v & 0xff;
      };
      be32(0, 0x4c433033u);  // "LC03": a fragment of a long message
      be32(4, seq_);
      be32(8, static_cast<uint32_t>(data.size()));
      be32(12, static_cast<uint32_t>(k * kFrag));
      p[16] = static_cast<uint8_t>(k >> 8), p[17] = static_cast<uint8_t>(k);
      p[18] = static_cast<uint8_t>(n >> 8), p[19] = static_cast<uint8_t>(n);
      if (k == 0) p.insert(p.end(), channel.c_str(), channel.c_str() + channel.size() + 1);
      const size_t from = k * kFrag, to = std::min(data.size(), from + kFrag);
      p.insert(p.end(), data.begin() + static_cast<std::ptrdiff_t>(from),
               data.begin() + static_cast<std::ptrdiff_t>(to));
      ::sendto(fd_, p.data(), p.size(), 0, reinterpret_cast<const sockaddr*>(&to_), sizeof to_);
    }
  }

 private:
  int fd_;
  sockaddr_in to_{};
  uint32_t seq_ = 0x7000;
};

// Collects the process's status reports with their arrival times (through
// liblcm's C API: lcm-cpp's typed handlers are not needed here).
class StatusListener {
 public:
  StatusListener(const std::string& url, const std::string& channel)
      : lcm_(lcm_create(url.c_str())) {
    lcm_subscribe(lcm_, channel.c_str(), &StatusListener::on_status, this);
    thread_ = std::thread([this] {
      while (!stop_) lcm_handle_timeout(lcm_, 50);
    });
  }
  ~StatusListener() {
    stop_ = true;
    thread_.join();
    lcm_destroy(lcm_);
  }
  std::vector<std::pair<double, r2d::status_t>> reports() {
    std::lock_guard<std::mutex> g(mu_);
    return reports_;
  }
  bool wait_for(const std::function<bool(const r2d::status_t&)>& pred, double timeout_s) {
    const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (Clock::now() < end) {
      {
        std::lock_guard<std::mutex> g(mu_);
        for (const auto& r : reports_)
          if (pred(r.second)) return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }

 private:
  static void on_status(const lcm_recv_buf_t* rbuf, const char*, void* user) {
    auto* self = static_cast<StatusListener*>(user);
    r2d::status_t s;
    if (s.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    std::lock_guard<std::mutex> g(self->mu_);
    self->reports_.emplace_back(
        std::chrono::duration<double>(Clock::now().time_since_epoch()).count(), s);
  }
  lcm_t* lcm_;
  std::atomic<bool> stop_{false};
  std::mutex mu_;
  std::vector<std::pair<double, r2d::status_t>> reports_;
  std::thread thread_;
};

enum Stream { kDepth = 0, kPose = 1, kChassis = 2 };

struct Sent {
  int64_t stream[3] = {0, 0, 0};  // messages of each valid stream, opening and closing included
  int64_t extras[3] = {0, 0, 0};  // malformed or oversized messages, none valid
  int64_t torn = 0;               // depth messages with a fragment left out
};

// Drives the three streams at `speedup` x nominal for `seconds`, mixing in
// malformed messages; `jump(t)` may shift the streams' utime at wall time t.
// Depth frames go to frames_url (its port frames_port) when given, else
// with the rest.
class Flood {
 public:
  Flood(const r2d::Config& cfg, const Templates& t, const std::string& url, int port,
        const std::string& frames_url = "", int frames_port = 0)
      : cfg_(cfg),
        t_(t),
        lcm_(url),
        frames_lcm_(frames_url.empty() ? url : frames_url),
        torn_(frames_url.empty() ? port : frames_port) {
    const double rates[3] = {cfg.camera.rate, cfg.onboard.pose_rate, cfg.onboard.chassis_rate};
    for (int s = 0; s < 3; ++s) period_us_[s] = std::llround(1e6 / rates[s]);
    const std::string* ch[3] = {&cfg.channels.depth, &cfg.channels.pose, &cfg.channels.chassis};
    for (int s = 0; s < 3; ++s) channel_[s] = *ch[s];
    utime0_ = std::chrono::duration_cast<std::chrono::microseconds>(
                  std::chrono::system_clock::now().time_since_epoch())
                  .count();
  }

  // One valid message of stream s at its next slot.
  void send_stream(int s) {
    const auto& pool = s == kDepth ? t_.depth : s == kPose ? t_.pose : t_.chassis;
    std::vector<uint8_t> b = pool[static_cast<size_t>(slot_[s]) % pool.size()];
    put_be64(&b, 8, utime(s));
    (s == kDepth ? frames_lcm_ : lcm_)
        .publish(channel_[s], b.data(), static_cast<unsigned>(b.size()));
    ++slot_[s];
    ++sent_.stream[s];
  }

  void run(double seconds, double speedup, const std::function<void(double)>& each_tick = {}) {
    const auto t0 = Clock::now();
    std::mt19937 rng(7);
    int64_t ticks = 0;
    for (;;) {
      const double t = std::chrono::duration<double>(Clock::now() - t0).count();
      if (t >= seconds) break;
      if (each_tick) each_tick(t);
      for (int s = 0; s < 3; ++s) {
        const double due = t * speedup * 1e6 / static_cast<double>(period_us_[s]);
        while (static_cast<double>(slot_[s] - slot_start_[s]) < due) {
          send_stream(s);
          if (slot_[s] % 40 == 0) send_extra(s, rng);
        }
      }
      if (++ticks % 500 == 0) {  // every ~0.25 s: a torn depth message, an oversized one
        std::vector<uint8_t> b = t_.depth[0];
        put_be64(&b, 8, utime(kDepth));
        torn_.send(channel_[kDepth], b, static_cast<int>(ticks / 500));
        ++sent_.torn;
        if (ticks % 4000 == 0) send_oversized();
      }
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
    for (int s = 0; s < 3; ++s) slot_start_[s] = slot_[s];
  }

  void jump_utime(int64_t by_us) { offset_us_ += by_us; }
  const Sent& sent() const { return sent_; }
  // utime of the last valid message of stream s sent (after the last jump).
  int64_t last_sent_utime(int s) const { return utime(s) - period_us_[s]; }

 private:
  int64_t utime(int s) const { return utime0_ + offset_us_ + slot_[s] * period_us_[s]; }

  // A message no validator may accept, of one of several kinds.
  void send_extra(int s, std::mt19937& rng) {
    const auto& pool = s == kDepth ? t_.depth : s == kPose ? t_.pose : t_.chassis;
    std::vector<uint8_t> b = pool[0];
    put_be64(&b, 8, utime(s) - period_us_[s]);  // never ahead of the stream
    switch (rng() % 4) {
      case 0:  // garbage
        b.resize(16 + rng() % 400);
        for (auto& c : b) c = static_cast<uint8_t>(rng());
        break;
      case 1: b.resize(b.size() / 2); break;  // truncated
      case 2: b[0] ^= 0x5a; break;            // another type's hash
      default: {                              // a NaN where a number must be
        const double nan = std::nan("");
        uint64_t bits;
        std::memcpy(&bits, &nan, 8);
        // depth: fx; pose: position[0]; chassis: bogie_left (valid bits set)
        const size_t at = s == kDepth ? 24 : 16;
        put_be64(&b, at, static_cast<int64_t>(bits));
        if (s == kChassis) b[b.size() - 1] = 0x7;
        break;
      }
    }
    (s == kDepth ? frames_lcm_ : lcm_)
        .publish(channel_[s], b.data(), static_cast<unsigned>(b.size()));
    ++sent_.extras[s];
  }

  // A depth frame declaring more bytes than the configured maximum.
  void send_oversized() {
    std::vector<uint8_t> b = t_.depth[0];
    const size_t n = static_cast<size_t>(cfg_.max_depth_bytes()) + 64;
    b.resize(r2d::kDepthHeaderBytes + n, 0);
    const auto nb = static_cast<uint32_t>(n);
    for (int i = 0; i < 4; ++i)
      b[r2d::kDepthNbytesOffset + static_cast<size_t>(i)] =
          static_cast<uint8_t>(nb >> (8 * (3 - i)));
    put_be64(&b, 8, utime(kDepth) - period_us_[kDepth]);
    frames_lcm_.publish(channel_[kDepth], b.data(), static_cast<unsigned>(b.size()));
    ++sent_.extras[kDepth];
  }

  const r2d::Config& cfg_;
  const Templates& t_;
  lcm::LCM lcm_, frames_lcm_;
  TornSender torn_;
  std::string channel_[3];
  int64_t period_us_[3];
  int64_t slot_[3] = {0, 0, 0}, slot_start_[3] = {0, 0, 0};
  int64_t utime0_ = 0, offset_us_ = 0;
  Sent sent_;
};

struct FloodFixture : ::testing::Test {
  void SetUp() override {
    dir = r2d::test::make_temp_dir("flood");
    config = r2d::test::write_test_config(dir, 1.0);
    // At 10x, the default 5 s of utime beyond which a gap counts as a pause,
    // not as losses, is half a second of wall time: a sanitized process
    // falling behind the flood for that long would make lost depth frames
    // uncountable. 60 s keeps the accounting exact (the 1 h jump is still
    // one).
    const std::string text = r2d::test::read_file(config);
    const std::string key = "max_time_jump: 5.0";
    ASSERT_NE(text.find(key), std::string::npos);
    r2d::test::write_file(
        config, std::string(text).replace(text.find(key), key.size(), "max_time_jump: 60.0"));
    cfg = r2d::load_config(config);
    ASSERT_EQ(cfg.onboard.max_time_jump, 60.0);
    templates = load_templates(cfg, dir);
    port = test_port();
    url = "udpm://239.255.76.67:" + std::to_string(port) + "?ttl=0&recv_buf_size=4194304";
  }
  std::string dir, config, url;
  int port = 0;
  r2d::Config cfg;
  Templates templates;
};

int64_t total_rejected(const r2d::channel_stats_t& k) {
  int64_t n = 0;
  for (int r = 0; r < r2d::kNumReasons; ++r) n += k.rejected[r];
  return n;
}

// Mean and longest of the intervals between status reports.
struct Periods {
  double mean = 0, worst = 0;
  explicit Periods(const std::vector<double>& p) {
    for (double v : p) {
      mean += v / static_cast<double>(p.size());
      worst = std::max(worst, v);
    }
  }
};

void print_figures(const r2d::status_t& s, const Sent& sent, long rss0, long rss1,
                   const std::vector<double>& periods) {
  std::printf("flood figures (sent | received accepted missed | rejected by reason):\n");
  for (int c = 0; c < 3; ++c) {
    const r2d::channel_stats_t& k = s.channels[c];
    std::printf("  %-12s stream %7lld extras %5lld | %8lld %8lld %7lld |", k.channel.c_str(),
                static_cast<long long>(sent.stream[c]), static_cast<long long>(sent.extras[c]),
                static_cast<long long>(k.received), static_cast<long long>(k.accepted),
                static_cast<long long>(k.missed));
    for (int r = 0; r < r2d::kNumReasons; ++r)
      if (k.rejected[r] > 0)
        std::printf(" %s %lld", r2d::reason_name(static_cast<r2d::Reason>(r)),
                    static_cast<long long>(k.rejected[r]));
    std::printf("\n");
  }
  const Periods per(periods);
  std::printf(
      "  torn depth messages sent %lld; RSS %ld -> %ld kB; status periods %zu, mean %.3f s, "
      "max %.3f s\n",
      static_cast<long long>(sent.torn), rss0, rss1, periods.size(), per.mean, per.worst);
}

// Waits (up to timeout_s) until the process's reports say it has taken in
// the last message sent on each of `streams`. A slow process (sanitized, or
// starved of CPU) may still be working through a backlog of queued input
// when the flood ends, and its final drain is bounded: a SIGTERM sent then
// would leave the tail uncounted, which is not what these tests measure.
bool caught_up(StatusListener& status, const Flood& flood, std::vector<int> streams,
               double timeout_s) {
  std::vector<int64_t> want;
  for (int s : streams) want.push_back(flood.last_sent_utime(s));
  return status.wait_for(
      [&](const r2d::status_t& r) {
        for (size_t k = 0; k < streams.size(); ++k)
          if (r.channels[streams[k]].last_utime != want[k]) return false;
        return true;
      },
      timeout_s);
}

// The flood's end: closing messages on every stream, the process given time
// to take them in - poses and encoders are never dropped, a depth frame may
// be (its queue full behind a busy handler), so another is sent until one is
// in - then SIGTERM.
void close_flood(Flood& flood, StatusListener& status, Subprocess& onboard) {
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  for (int s = 0; s < 3; ++s) flood.send_stream(s);
  EXPECT_TRUE(caught_up(status, flood, {kPose, kChassis}, 60)) << "poses and encoders not taken in";
  for (int k = 0; k < 10 && !caught_up(status, flood, {kDepth}, 3); ++k) flood.send_stream(kDepth);
  onboard.signal(SIGTERM);
}
}  // namespace

TEST_F(FloodFixture, TenTimesNominalRatesWithMalformedOversizedAndTornMessages) {
  Subprocess onboard({R2D_ONBOARD_BIN, "--config", config, "--lcm-url", url, "--quiet"},
                     dir + "/onboard.txt");
  StatusListener status(url, cfg.channels.status);
  ASSERT_TRUE(status.wait_for([](const r2d::status_t&) { return true; }, 20))
      << r2d::test::read_file(dir + "/onboard.txt");
  Flood flood(cfg, templates, url, port);
  for (int s = 0; s < 3; ++s) flood.send_stream(s);  // opening messages, surely received
  std::this_thread::sleep_for(std::chrono::milliseconds(300));

  const double seconds = flood_seconds();
  long rss0 = -1;
  flood.run(seconds, 10.0, [&](double t) {
    if (rss0 < 0 && t > std::min(5.0, seconds / 4)) {
      rss0 = rss_kb(onboard.pid());
    }
  });
  const long rss1 = rss_kb(onboard.pid());
  ASSERT_TRUE(onboard.running()) << r2d::test::read_file(dir + "/onboard.txt");
  close_flood(flood, status, onboard);
  ASSERT_EQ(onboard.wait(10), 0) << r2d::test::read_file(dir + "/onboard.txt");
  ASSERT_TRUE(status.wait_for([](const r2d::status_t& s) { return s.shutting_down == 1; }, 5));

  const auto reports = status.reports();
  const r2d::status_t& last = reports.back().second;
  ASSERT_EQ(last.shutting_down, 1);
  std::vector<double> periods;
  for (size_t i = 1; i < reports.size(); ++i)
    if (!reports[i].second.shutting_down)
      periods.push_back(reports[i].first - reports[i - 1].first);
  const Sent& sent = flood.sent();
  print_figures(last, sent, rss0, rss1, periods);

  for (int c = 0; c < 3; ++c) {
    const r2d::channel_stats_t& k = last.channels[c];
    SCOPED_TRACE(k.channel);
    const int64_t rejected = total_rejected(k);
    EXPECT_EQ(k.received, k.accepted + rejected);
    // Every stream message was accepted or is counted missed.
    // (Losses uncounted only after a gap long enough to pass for a clock jump,
    // whose first message is then refused as one.)
    const int64_t jumps = k.rejected[static_cast<int>(r2d::Reason::kTimeJump)];
    if (jumps == 0) {
      EXPECT_EQ(k.accepted + k.missed, sent.stream[c]);
    } else {
      EXPECT_LE(k.accepted + k.missed + jumps, sent.stream[c]);
    }
    // No malformed message was accepted; each one received was rejected.
    EXPECT_LE(rejected - jumps, sent.extras[c]);
    if (k.missed == 0) {
      EXPECT_EQ(rejected, sent.extras[c]);
    }
    EXPECT_GT(k.accepted, 0);
  }
  EXPECT_GT(last.channels[kDepth].rejected[static_cast<int>(r2d::Reason::kTooLarge)] +
                last.channels[kDepth].missed,
            0);
  // Memory stays flat: all buffers were sized at start-up. (Not under
  // AddressSanitizer: its quarantine keeps every freed block, liblcm's
  // per-message fragment buffers included, for a while.)
  ASSERT_GT(rss0, 0);
#ifndef R2D_SANITIZED
  EXPECT_LE(rss1, rss0 + rss0 / 20 + 4096) << "RSS grew from " << rss0 << " to " << rss1 << " kB";
#endif
  // Status keeps its 1 s period while the inputs flood in.
  ASSERT_GE(periods.size(), static_cast<size_t>(seconds * 0.8));
  const Periods per(periods);
  EXPECT_NEAR(per.mean, 1.0, 0.1);
  EXPECT_LT(per.worst, 2.0);
}

// Threads spinning on every core until destroyed: CPU contention, so that
// the process's handler falls behind the flood.
class Spinners {
 public:
  explicit Spinners(int n) {
    for (int k = 0; k < n; ++k)
      threads_.emplace_back([this] {
        volatile uint64_t x = 0;
        while (!stop_) x = x + 1;
      });
  }
  ~Spinners() {
    stop_ = true;
    for (auto& t : threads_) t.join();
  }

 private:
  std::atomic<bool> stop_{false};
  std::vector<std::thread> threads_;
};

// The same flood with the machine's cores busy beside the process, frames on
// the provider of the rest and then on their own (--image-lcm-url, another
// port): the handler falls behind, and what it must drop is depth frames
// (a 10 Hz map from a 300 Hz flood loses nothing by it), never poses or
// encoders. Before the small streams' subscription queues were sized
// (liblcm's default of 30 messages) poses and encoders lost 3-4 % here and
// depth 0.2 %.
TEST_F(FloodFixture, SmallMessagesAreNotStarvedByFramesUnderCpuContention) {
#ifdef R2D_SANITIZED
  // What is dropped under overload is a property of the process's speed; a
  // sanitized build runs several times slower than the one a rover runs.
  GTEST_SKIP() << "a timing property: measured on the Release build only";
#endif
  const double seconds = std::min(10.0, std::max(6.0, flood_seconds() / 6));
  const Spinners busy(2);
  for (bool own : {false, true}) {
    SCOPED_TRACE(own ? "frames on their own provider" : "one provider");
    const int frames_port = own ? port + 1 : 0;
    const std::string frames_url =
        own ? "udpm://239.255.76.67:" + std::to_string(frames_port) + "?ttl=0&recv_buf_size=4194304"
            : "";
    std::vector<std::string> args = {R2D_ONBOARD_BIN, "--config", config,
                                     "--lcm-url",     url,        "--quiet"};
    if (own) args.insert(args.end(), {"--image-lcm-url", frames_url});
    Subprocess onboard(args, dir + "/onboard.txt");
    StatusListener status(url, cfg.channels.status);
    ASSERT_TRUE(status.wait_for([](const r2d::status_t&) { return true; }, 20))
        << r2d::test::read_file(dir + "/onboard.txt");
    Flood flood(cfg, templates, url, port, frames_url, frames_port);
    for (int s = 0; s < 3; ++s) flood.send_stream(s);
    flood.run(seconds, 10.0);
    close_flood(flood, status, onboard);
    ASSERT_EQ(onboard.wait(10), 0) << r2d::test::read_file(dir + "/onboard.txt");
    ASSERT_TRUE(status.wait_for([](const r2d::status_t& s) { return s.shutting_down == 1; }, 5));
    r2d::status_t last;
    for (const auto& r : status.reports())
      if (r.second.shutting_down) last = r.second;
    std::printf("%s:\n", own ? "frames on their own provider" : "one provider");
    print_figures(last, flood.sent(), 0, 0, {});
    const Sent& sent = flood.sent();
    for (int c = 0; c < 3; ++c) {
      const r2d::channel_stats_t& k = last.channels[c];
      SCOPED_TRACE(k.channel);
      EXPECT_EQ(k.received, k.accepted + total_rejected(k));
      EXPECT_GT(k.accepted, sent.stream[c] / 2);
      // Poses and encoders: at most one message in 500 lost.
      if (c != kDepth) {
        EXPECT_LE(sent.stream[c] - k.accepted, sent.stream[c] / 500);
      }
    }
  }
}

TEST_F(FloodFixture, UtimeJumpsAndSigtermMidFloodStillGiveTheFinalReport) {
  Subprocess onboard({R2D_ONBOARD_BIN, "--config", config, "--lcm-url", url, "--quiet"},
                     dir + "/onboard.txt");
  StatusListener status(url, cfg.channels.status);
  ASSERT_TRUE(status.wait_for([](const r2d::status_t&) { return true; }, 20));
  Flood flood(cfg, templates, url, port);
  const double rates[3] = {cfg.camera.rate, cfg.onboard.pose_rate, cfg.onboard.chassis_rate};
  const double seconds = std::min(16.0, std::max(8.0, flood_seconds() / 4));
  bool stepped = false, ahead = false, term = false;
  int64_t fused_before_step = -1, fused_before_ahead = -1;
  flood.run(seconds, 10.0, [&](double t) {
    if (!stepped && t > seconds * 0.25) {
      stepped = true;
      const auto r = status.reports();
      fused_before_step = r.empty() ? 0 : r.back().second.frames_fused;
      flood.jump_utime(-20'000'000);  // 20 s back
    }
    if (!ahead && t > seconds * 0.5) {
      ahead = true;
      fused_before_ahead = status.reports().back().second.frames_fused;
      flood.jump_utime(3'600'000'000LL);  // 1 h on
    }
    if (!term && t > seconds * 0.75) term = true, onboard.signal(SIGTERM);
  });
  // SIGTERM arrived while the flood was on: the process stops within its
  // bounded drain and sends its final report.
  EXPECT_EQ(onboard.wait(10), 0) << r2d::test::read_file(dir + "/onboard.txt");
  ASSERT_TRUE(status.wait_for([](const r2d::status_t& s) { return s.shutting_down == 1; }, 5))
      << r2d::test::read_file(dir + "/onboard.txt");
  r2d::status_t last;
  for (const auto& r : status.reports())
    if (r.second.shutting_down) last = r.second;
  const int n = cfg.onboard.reanchor_after;
  ASSERT_GT(n, 1);
  // Fusing went on after the step back (the last report before the jump
  // ahead came at least a second after it; at 10x, 100 frames a second are
  // fused).
  EXPECT_GT(fused_before_ahead, fused_before_step + 20)
      << "fused " << fused_before_step << " before the step back";
  std::printf("  frames fused: %lld before the step back, %lld before the jump ahead, %lld\n",
              static_cast<long long>(fused_before_step), static_cast<long long>(fused_before_ahead),
              static_cast<long long>(last.frames_fused));
  for (int c = 0; c < 3; ++c) {
    const r2d::channel_stats_t& k = last.channels[c];
    SCOPED_TRACE(k.channel);
    const int64_t rejected = total_rejected(k);
    EXPECT_EQ(k.received, k.accepted + rejected);
    // Backwards by 20 s: re-anchored on the n-th older message in a row
    // (not 20 s of messages later, as before re-anchoring); forwards by an
    // hour: refused once, then re-anchored.
    const int64_t back = k.rejected[static_cast<int>(r2d::Reason::kTimeBackwards)];
    EXPECT_EQ(k.reanchored, 1);
    EXPECT_GE(back, n - 1);
    EXPECT_LT(back, 2 * n);  // a stray old-clock message restarts the run at most once
    EXPECT_GE(k.rejected[static_cast<int>(r2d::Reason::kTimeJump)], 1);
    EXPECT_GT(k.accepted, 0);
    std::printf(
        "  %-12s received %lld accepted %lld backwards %lld reanchored %lld jump %lld missed %lld"
        " (20 s of this stream: %lld messages)\n",
        k.channel.c_str(), static_cast<long long>(k.received), static_cast<long long>(k.accepted),
        static_cast<long long>(back), static_cast<long long>(k.reanchored),
        static_cast<long long>(k.rejected[static_cast<int>(r2d::Reason::kTimeJump)]),
        static_cast<long long>(k.missed), static_cast<long long>(20 * rates[c]));
  }
}
