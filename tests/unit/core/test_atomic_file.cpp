#include <fcntl.h>
#include <poll.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>

#include "sonomap/core/atomic_file.hpp"

namespace sonomap {
namespace {

std::string readAll(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(AtomicFile, ReplacesOnlyOnSuccessAndLeavesNoTemporary) {
  const auto dir = std::filesystem::temp_directory_path() / "sonomap_atomic_test";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const auto path = dir / "map.smap";
  ASSERT_TRUE(writeFileAtomically(path, [](std::ostream& out) {
                out << "first";
                return Status{};
              }).ok());
  EXPECT_EQ(readAll(path), "first");
  // A writer that fails half-way must leave the old file intact.
  const Status failed = writeFileAtomically(path, [](std::ostream& out) -> Status {
    out << "half";
    return makeError("simulated failure");
  });
  EXPECT_FALSE(failed.ok());
  EXPECT_EQ(readAll(path), "first");
  int entries = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir)) ++entries;
  EXPECT_EQ(entries, 1) << "a temporary file was left behind";
  EXPECT_FALSE(
      writeFileAtomically(dir / "no_such_dir" / "x", [](std::ostream&) { return Status{}; }).ok());
  std::filesystem::remove_all(dir);
}

namespace fs = std::filesystem;

Status writeText(const fs::path& path, const std::string& text) {
  return writeFileAtomically(path, [&](std::ostream& out) {
    out << text;
    return Status{};
  });
}

fs::path freshDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

int countEntries(const fs::path& dir) {
  int entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++entries;
  return entries;
}

TEST(AtomicFile, CharacterDeviceIsWrittenThroughAndStaysADevice) {
  // A private null device first (needs root for mknod): a regression then replaces that node, not
  // the machine's /dev/null.
  const fs::path dir = freshDir("sonomap_atomic_device");
  const fs::path nul = dir / "nul";
  if (::mknod(nul.c_str(), S_IFCHR | 0666, makedev(1, 3)) == 0) {
    const Status s = writeText(nul, "into the void");
    ASSERT_TRUE(s.ok()) << s.error().message;
    ASSERT_TRUE(fs::is_character_file(nul)) << "the device node was replaced by a regular file";
    EXPECT_EQ(countEntries(dir), 1) << "a temporary file was left behind";
  }
  const Status s = writeText("/dev/null", "into the void");
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
  fs::remove_all(dir);
}

TEST(AtomicFile, SymbolicLinkStaysALinkAndItsTargetGetsTheContent) {
  const fs::path dir = freshDir("sonomap_atomic_link");
  const fs::path other = freshDir("sonomap_atomic_link_target");
  ASSERT_TRUE(writeText(dir / "real.txt", "old").ok());
  fs::create_symlink("real.txt", dir / "link.txt");              // relative to the link's folder
  fs::create_symlink("link.txt", dir / "chain.txt");             // a link to a link
  fs::create_symlink(other / "elsewhere.txt", dir / "far.txt");  // absolute, other folder
  fs::create_symlink("not_yet.txt", dir / "dangling.txt");

  Status s = writeText(dir / "link.txt", "new");
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_TRUE(fs::is_symlink(dir / "link.txt"));
  EXPECT_EQ(readAll(dir / "real.txt"), "new");

  s = writeText(dir / "chain.txt", "chained");
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_TRUE(fs::is_symlink(dir / "chain.txt"));
  EXPECT_TRUE(fs::is_symlink(dir / "link.txt"));
  EXPECT_EQ(readAll(dir / "real.txt"), "chained");

  s = writeText(dir / "far.txt", "far");
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_TRUE(fs::is_symlink(dir / "far.txt"));
  EXPECT_EQ(readAll(other / "elsewhere.txt"), "far");

  s = writeText(dir / "dangling.txt", "created");
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_TRUE(fs::is_symlink(dir / "dangling.txt"));
  EXPECT_EQ(readAll(dir / "not_yet.txt"), "created");

  // Only the files and links made above: no temporaries in either folder.
  EXPECT_EQ(countEntries(dir), 6);
  EXPECT_EQ(countEntries(other), 1);
  fs::remove_all(dir);
  fs::remove_all(other);
}

TEST(AtomicFile, LinkLoopIsAnErrorNamingThePath) {
  const fs::path dir = freshDir("sonomap_atomic_loop");
  fs::create_symlink("b", dir / "a");
  fs::create_symlink("a", dir / "b");
  const Status s = writeText(dir / "a", "x");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message, (dir / "a").string() + ": too many levels of symbolic links");
  EXPECT_TRUE(fs::is_symlink(dir / "a"));
  fs::remove_all(dir);
}

TEST(AtomicFile, FifoIsWrittenThroughToItsReader) {
  const fs::path dir = freshDir("sonomap_atomic_fifo");
  const fs::path fifo = dir / "pipe";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  // Opened here, non-blocking, so that the writer's open does not wait and a writer that replaces
  // the FIFO instead of writing to it makes the reader time out rather than hang.
  const int fd = ::open(fifo.c_str(), O_RDONLY | O_NONBLOCK);
  ASSERT_GE(fd, 0);
  const std::string text(200000, 'x');  // more than a pipe buffer: the reader must drain it
  std::string received;
  std::thread reader([&] {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    char buffer[4096];
    while (std::chrono::steady_clock::now() < deadline) {
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, 100) <= 0) continue;
      const ssize_t n = ::read(fd, buffer, sizeof(buffer));
      if (n > 0) received.append(buffer, static_cast<std::size_t>(n));
      if (n == 0 && !received.empty()) break;  // the writer closed its end
    }
  });
  const Status s = writeText(fifo, text);
  reader.join();
  ::close(fd);
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_TRUE(fs::is_fifo(fifo)) << "the FIFO was replaced by a regular file";
  EXPECT_EQ(received.size(), text.size());
  EXPECT_EQ(countEntries(dir), 1) << "a temporary file was left behind";
  fs::remove_all(dir);
}

TEST(AtomicFile, DirectoryTargetIsAnErrorNamingThePath) {
  const fs::path dir = freshDir("sonomap_atomic_dir");
  fs::create_directories(dir / "sub");
  const Status s = writeText(dir / "sub", "x");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message,
            (dir / "sub").string() + ": is a directory, cannot write a file in its place");
  EXPECT_TRUE(fs::is_directory(dir / "sub"));
  EXPECT_EQ(countEntries(dir), 1) << "a temporary file was left behind";
  fs::remove_all(dir);
}

TEST(AtomicFile, ReadingCheckNamesDirectoriesAndSpecialFiles) {
  const fs::path dir = freshDir("sonomap_atomic_read");
  ASSERT_TRUE(writeText(dir / "file", "x").ok());
  ASSERT_EQ(::mkfifo((dir / "pipe").c_str(), 0600), 0);
  EXPECT_TRUE(checkRegularFileForReading(dir / "file").ok());
  EXPECT_TRUE(checkRegularFileForReading(dir / "missing").ok());  // left to the reader
  Status s = checkRegularFileForReading(dir);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message, dir.string() + ": is a directory");
  s = checkRegularFileForReading(dir / "pipe");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message, (dir / "pipe").string() + ": not a regular file (a FIFO)");
  s = checkRegularFileForReading("/dev/zero");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().message, "/dev/zero: not a regular file (a character device)");
  fs::remove_all(dir);
}

}  // namespace
}  // namespace sonomap
