#include "calib/io/atomic_file.hpp"

#include <fcntl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <optional>
#include <system_error>
#include <vector>

#include "calib/error.hpp"

namespace calib::io {
namespace {

namespace fs = std::filesystem;

// Symlinks followed before a path counts as a loop (Linux's own limit).
constexpr int kMaxLinks = 40;

std::string Errno() { return std::strerror(errno); }

[[noreturn]] void Fail(const fs::path& path, const std::string& what) {
  throw Error(ErrorCode::kOther, path.string() + ": " + what);
}

std::optional<int> ParseDescriptor(std::string_view digits) {
  int fd = -1;
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), fd);
  if (ec != std::errc() || end != digits.data() + digits.size() || fd < 0) return std::nullopt;
  return fd;
}

// The descriptor a path names by the kernel's own aliases (/dev/stdout,
// /dev/fd/N, /proc/self/fd/N, /proc/<this pid>/fd/N): writing there means
// writing to that descriptor, whatever it is open on (a pipe, a terminal, a
// file opened for appending), so it is not followed like a link.
std::optional<int> DescriptorAlias(const fs::path& path) {
  const std::string p = path.lexically_normal().string();
  if (p == "/dev/stdout") return 1;
  if (p == "/dev/stderr") return 2;
  const std::string self_pid = "/proc/" + std::to_string(::getpid()) + "/fd/";
  for (const std::string& prefix : {std::string("/dev/fd/"), std::string("/proc/self/fd/"),
                                   std::string("/proc/thread-self/fd/"), self_pid}) {
    if (p.size() > prefix.size() && p.compare(0, prefix.size(), prefix) == 0)
      return ParseDescriptor(std::string_view(p).substr(prefix.size()));
  }
  return std::nullopt;
}

fs::path ReadLink(const fs::path& link) {
  std::vector<char> buffer(256);
  for (;;) {
    const ssize_t n = ::readlink(link.c_str(), buffer.data(), buffer.size());
    if (n < 0) Fail(link, "cannot read the symlink (" + Errno() + ")");
    if (static_cast<size_t>(n) < buffer.size()) {
      const fs::path target(std::string(buffer.data(), static_cast<size_t>(n)));
      return target.is_absolute() ? target : link.parent_path() / target;
    }
    buffer.resize(buffer.size() * 2);
  }
}

ResolvedOutput NewFile(const fs::path& path) {
  const fs::path folder = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  std::error_code ec;
  if (!fs::is_directory(folder, ec))
    Fail(path, "the folder " + folder.string() + " does not exist; create it first");
  ResolvedOutput out;
  out.path = path;
  return out;
}

// Where a path that lstat described (not a symlink) leads.
ResolvedOutput Classify(const fs::path& path, const struct stat& st,
                                       const fs::path& asked) {
  ResolvedOutput out;
  out.path = path;
  if (S_ISREG(st.st_mode)) {
    out.replaces = true;
    out.mode = static_cast<unsigned>(st.st_mode & 07777);
    return out;
  }
  if (S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode) || S_ISSOCK(st.st_mode)) {
    out.kind = OutputKind::kStream;
    out.is_socket = S_ISSOCK(st.st_mode);
    return out;
  }
  if (S_ISDIR(st.st_mode))
    ThrowUsage(asked.string() + " is a folder; an output must name a file (a path inside it)");
  if (S_ISBLK(st.st_mode))
    ThrowUsage(asked.string() + " is a block device; calib writes outputs to files, character "
                                "devices, FIFOs and sockets only, never over a disk's blocks");
  ThrowUsage(asked.string() + " is neither a file, a device, a FIFO nor a socket; choose another "
                              "output path");
}

// Opens a stream target for writing: a device or FIFO by open (a FIFO waits
// for its reader, as a shell's redirection does), a socket by connect.
int OpenStream(const ResolvedOutput& r) {
  if (!r.is_socket) {
    const int fd = ::open(r.path.c_str(), O_WRONLY | O_CLOEXEC | O_NOCTTY);
    if (fd < 0) Fail(r.path, "cannot open for writing (" + Errno() + ")");
    return fd;
  }
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  const std::string name = r.path.string();
  if (name.size() >= sizeof address.sun_path)
    Fail(r.path, "the socket's path is too long to connect to");
  std::memcpy(address.sun_path, name.c_str(), name.size() + 1);
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) Fail(r.path, "cannot create a socket (" + Errno() + ")");
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) != 0) {
    const std::string why = Errno();
    ::close(fd);
    Fail(r.path, "cannot connect to the socket (" + why + ")");
  }
  return fd;
}

void CloseChecked(int fd, const fs::path& name) {
  if (::close(fd) != 0 && errno != EINTR) Fail(name, "the write failed on close (" + Errno() + ")");
}

// The standard streams hold text written before this output: it goes first.
void FlushBeforeDescriptor(int fd) {
  if (fd == 1) std::cout.flush();
  if (fd == 2) std::cerr.flush();
  if (fd == 1 || fd == 2) std::fflush(fd == 1 ? stdout : stderr);
}

// Writes `bytes` through to a stream or descriptor target.
void WriteThrough(const ResolvedOutput& r, std::string_view bytes, const fs::path& asked) {
  if (r.kind == OutputKind::kDescriptor) {
    FlushBeforeDescriptor(r.descriptor);
    WriteAllTo(r.descriptor, bytes, asked.string());
    return;
  }
  const int fd = OpenStream(r);
  try {
    WriteAllTo(fd, bytes, asked.string());
  } catch (...) {
    ::close(fd);
    throw;
  }
  CloseChecked(fd, asked);
}

fs::path TemporaryName(const fs::path& beside) {
  static std::atomic<unsigned> counter{0};
  fs::path tmp = beside;
  tmp += ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
  return tmp;
}

// Renames a finished temporary file over (or to) a regular-file target.
void MoveIntoPlace(const fs::path& tmp, const ResolvedOutput& r, const fs::path& asked) {
  if (r.replaces && ::chmod(tmp.c_str(), static_cast<mode_t>(r.mode)) != 0)
    Fail(asked, "cannot give the new file the old one's permissions (" + Errno() + ")");
  std::error_code ec;
  fs::rename(tmp, r.path, ec);
  if (ec) Fail(asked, "cannot move the finished output into place (" + ec.message() + ")");
}

// Copies a finished temporary file through to a stream or descriptor target.
void CopyThrough(const fs::path& tmp, const ResolvedOutput& r, const fs::path& asked) {
  const int in = ::open(tmp.c_str(), O_RDONLY | O_CLOEXEC);
  if (in < 0) Fail(asked, "cannot read back the finished output (" + Errno() + ")");
  const bool own = r.kind != OutputKind::kDescriptor;
  int out = -1;
  try {
    if (own) out = OpenStream(r);
    else FlushBeforeDescriptor(out = r.descriptor);
    std::vector<char> buffer(1 << 16);
    for (;;) {
      const ssize_t n = ::read(in, buffer.data(), buffer.size());
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) Fail(asked, "cannot read back the finished output (" + Errno() + ")");
      if (n == 0) break;
      WriteAllTo(out, std::string_view(buffer.data(), static_cast<size_t>(n)), asked.string());
    }
  } catch (...) {
    ::close(in);
    if (own && out >= 0) ::close(out);
    throw;
  }
  ::close(in);
  if (own) CloseChecked(out, asked);
}

void RemoveQuietly(const fs::path& path) {
  std::error_code ignored;
  fs::remove(path, ignored);
}

}  // namespace

ResolvedOutput ResolveOutput(const fs::path& asked) {
  fs::path path = asked;
  for (int links = 0; links <= kMaxLinks; ++links) {
    if (const auto fd = DescriptorAlias(path)) {
      if (::fcntl(*fd, F_GETFD) < 0)
        Fail(asked, "names descriptor " + std::to_string(*fd) + ", which is not open");
      ResolvedOutput out;
      out.kind = OutputKind::kDescriptor;
      out.descriptor = *fd;
      out.path = path;
      return out;
    }
    struct stat st {};
    if (::lstat(path.c_str(), &st) != 0) {
      if (errno == ENOENT) return NewFile(path);
      Fail(asked, "cannot inspect " + path.string() + " (" + Errno() + ")");
    }
    if (!S_ISLNK(st.st_mode)) return Classify(path, st, asked);
    path = ReadLink(path);
  }
  Fail(asked, "too many levels of symlinks (a loop?)");
}

void WriteAllTo(int fd, std::string_view bytes, const std::string& name) {
  while (!bytes.empty()) {
    const ssize_t n = ::write(fd, bytes.data(), bytes.size());
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      throw Error(ErrorCode::kOther, name + ": cannot write (" + (n < 0 ? Errno() : "no progress") +
                                         "); is the disk full or the reader gone?");
    }
    bytes.remove_prefix(static_cast<size_t>(n));
  }
}

void WriteAtomically(const fs::path& path, const std::function<void(const fs::path&)>& write) {
  const ResolvedOutput r = ResolveOutput(path);
  const bool through = r.kind != OutputKind::kRegularFile;
  // A stream's output is made whole in the temporary folder first, so a
  // failure writes nothing to it.
  const fs::path tmp = through ? TemporaryName(fs::temp_directory_path() / "calib-output")
                               : TemporaryName(r.path);
  try {
    write(tmp);
    if (through) CopyThrough(tmp, r, path);
    else MoveIntoPlace(tmp, r, path);
  } catch (...) {
    RemoveQuietly(tmp);
    throw;
  }
  if (through) RemoveQuietly(tmp);
}

void WriteTextAtomically(const fs::path& path, std::string_view text) {
  const ResolvedOutput r = ResolveOutput(path);
  if (r.kind != OutputKind::kRegularFile) {
    WriteThrough(r, text, path);
    return;
  }
  const fs::path tmp = TemporaryName(r.path);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
  if (fd < 0) Fail(path, "cannot create a file in its folder (" + Errno() + "); is it writable?");
  try {
    try {
      WriteAllTo(fd, text, path.string());
    } catch (...) {
      ::close(fd);
      throw;
    }
    CloseChecked(fd, path);
    MoveIntoPlace(tmp, r, path);
  } catch (...) {
    RemoveQuietly(tmp);
    throw;
  }
}

void WriteOutputText(const std::string& target, std::string_view text) {
  if (target != "-") {
    WriteTextAtomically(target, text);
    return;
  }
  FlushBeforeDescriptor(1);
  WriteAllTo(1, text, "standard output");
}

bool FlushStandardOutput(std::string* why) {
  std::cout.flush();
  const bool stream_ok = !std::cout.fail();
  errno = 0;
  const bool flushed = std::fflush(stdout) == 0 && !std::ferror(stdout);
  if (stream_ok && flushed) return true;
  // errno tells the flush's own failure; an earlier write's is gone.
  if (why) *why = errno != 0 ? Errno() : "";
  return false;
}

}  // namespace calib::io
