// r2d's LCM log reader against logs written by r2d's LogWriter (the same
// format liblcm and lcm-logger write) and against damaged logs, including
// the one that crashes liblcm 1.3.1's own reader.
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "io/log_reader.hpp"
#include "io/log_writer.hpp"
#include "support/subprocess.hpp"

namespace {

struct Written {
  std::string channel;
  int64_t utime;
  std::string data;
};

std::vector<Written> sample_events() {
  std::vector<Written> w;
  for (int i = 0; i < 20; ++i)
    w.push_back({i % 3 == 0 ? "R2D_POSE" : "CHAN_" + std::to_string(i), 1'000'000 + 1000 * i,
                 std::string(static_cast<size_t>(7 * i), static_cast<char>('a' + i))});
  return w;
}

std::string write_log(const std::string& path, const std::vector<Written>& w) {
  r2d::LogWriter out(path, true);
  for (const Written& e : w) out.write_raw(e.channel, e.utime, e.data.data(), e.data.size());
  out.commit();
  return r2d::test::read_file(path);
}

// A record header by hand: sync, eventnum, timestamp, channel length, data length.
std::string record_header(int32_t channellen, int32_t datalen) {
  std::string h;
  auto be = [&](uint64_t v, int n) {
    for (int i = n - 1; i >= 0; --i) h.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
  };
  be(0xEDA1DA01u, 4);
  be(0, 8);
  be(5, 8);
  be(static_cast<uint32_t>(channellen), 4);
  be(static_cast<uint32_t>(datalen), 4);
  return h;
}

struct LogReaderTest : ::testing::Test {
  void SetUp() override { dir = r2d::test::make_temp_dir("logreader"); }
  std::string dir;
};

}  // namespace

TEST_F(LogReaderTest, ReadsBackEveryEventTheWriterWrote) {
  const auto w = sample_events();
  const std::string path = dir + "/a.log";
  write_log(path, w);
  r2d::LogReader in(path);
  r2d::LogEvent ev;
  size_t n = 0;
  while (in.next(&ev)) {
    ASSERT_LT(n, w.size());
    EXPECT_EQ(ev.channel, w[n].channel);
    EXPECT_EQ(ev.timestamp, w[n].utime);
    EXPECT_EQ(std::string(reinterpret_cast<const char*>(ev.data), ev.size), w[n].data);
    ++n;
  }
  EXPECT_EQ(n, w.size());
  EXPECT_FALSE(in.ended_early()) << in.error();
  EXPECT_EQ(in.skipped_bytes(), 0);
  EXPECT_EQ(in.offset(), in.file_bytes());
}

TEST_F(LogReaderTest, TruncatedLastRecordEndsEarlyAfterTheWholeOnes) {
  const auto w = sample_events();
  const std::string bytes = write_log(dir + "/a.log", w);
  for (size_t cut : {bytes.size() - 1, bytes.size() - 30, bytes.size() - 140}) {
    r2d::test::write_file(dir + "/cut.log", bytes.substr(0, cut));
    r2d::LogReader in(dir + "/cut.log");
    r2d::LogEvent ev;
    int n = 0;
    while (in.next(&ev)) ++n;
    EXPECT_GE(n, static_cast<int>(w.size()) - 3);
    EXPECT_LT(n, static_cast<int>(w.size()));
    EXPECT_TRUE(in.ended_early());
    EXPECT_NE(in.error().find("cut.log: byte "), std::string::npos) << in.error();
  }
}

TEST_F(LogReaderTest, HugeDeclaredLengthIsRefusedWithoutAllocating) {
  // liblcm 1.3.1's lcm_eventlog_read_next_event crashes on exactly this file
  // (datalen + 1 overflows; it then reads into a null buffer).
  const std::string path = dir + "/huge.log";
  r2d::test::write_file(path, record_header(4, 0x7fffffff) + "POSE" + std::string(100, 'x'));
  r2d::LogReader in(path);
  r2d::LogEvent ev;
  EXPECT_FALSE(in.next(&ev));
  EXPECT_TRUE(in.ended_early());
  EXPECT_NE(in.error().find("declares 2147483651 bytes"), std::string::npos) << in.error();
  // Within the file but above the reader's limit: refused the same way.
  r2d::test::write_file(path, record_header(4, 64) + "POSE" + std::string(64, 'x'));
  r2d::LogReader small(path, 32);
  EXPECT_FALSE(small.next(&ev));
  EXPECT_NE(small.error().find("above the 32-byte limit"), std::string::npos) << small.error();
  for (int32_t bad_channel : {0, -1, 1000}) {
    r2d::test::write_file(path, record_header(bad_channel, 1) + std::string(2000, 'c'));
    r2d::LogReader c(path);
    EXPECT_FALSE(c.next(&ev));
    EXPECT_NE(c.error().find("channel length"), std::string::npos) << c.error();
  }
}

TEST_F(LogReaderTest, GarbageBetweenRecordsIsSteppedOverAndCounted) {
  const auto w = sample_events();
  std::string bytes = write_log(dir + "/a.log", w);
  const std::string sync("\xED\xA1\xDA\x01", 4);
  const size_t second = bytes.find(sync, 4);
  bytes.insert(second, "GARBAGE");
  r2d::test::write_file(dir + "/g.log", bytes);
  r2d::LogReader in(dir + "/g.log");
  r2d::LogEvent ev;
  size_t n = 0;
  while (in.next(&ev)) ++n;
  EXPECT_EQ(n, w.size());
  EXPECT_EQ(in.skipped_bytes(), 7);
  EXPECT_FALSE(in.ended_early());
}

TEST_F(LogReaderTest, ReadsFromAMemoryStream) {
  const std::string bytes = write_log(dir + "/a.log", sample_events());
  std::FILE* f = fmemopen(const_cast<char*>(bytes.data()), bytes.size(), "rb");
  ASSERT_NE(f, nullptr);
  {
    r2d::LogReader in(f, "memory");
    r2d::LogEvent ev;
    int n = 0;
    while (in.next(&ev)) ++n;
    EXPECT_EQ(n, 20);
    EXPECT_EQ(in.file_bytes(), static_cast<int64_t>(bytes.size()));
  }
  std::fclose(f);
}

TEST_F(LogReaderTest, MissingFileIsAClearError) {
  try {
    r2d::LogReader in(dir + "/none.log");
    ADD_FAILURE() << "opened a missing file";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("none.log: cannot be read"), std::string::npos);
  }
}
