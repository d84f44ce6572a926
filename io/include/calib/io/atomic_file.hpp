// Outputs are never half-written and never replace what they point at
// (docs/robustness.md, "Writing outputs"):
// - a regular file, or a path that does not exist yet, is produced under a
//   temporary name in the destination folder and renamed into place once
//   complete (its permission bits kept when it replaces a file);
// - a symlink is followed (link by link) and its target written by the rule
//   for the target's kind, so the link stays a link;
// - a character device, a FIFO or a socket (/dev/null, a named pipe,
//   /dev/stdout or /proc/self/fd/N) is written through, once the output is
//   complete, without a rename;
// - a folder or a block device is refused (usage error, exit 2): writing a
//   disk's blocks is never what an output flag meant.
// Every write, flush and close is checked; a failure is an Error naming the
// output (ErrorCode::kOther, exit 1).
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <string_view>

namespace calib::io {

// How an output path is written, once its symlinks are followed.
enum class OutputKind {
  kRegularFile,  // created or replaced atomically (temporary file, rename)
  kStream,       // a character device, FIFO or socket: written through
  kDescriptor,   // one of this process's open descriptors (/dev/stdout, /proc/self/fd/N)
};

struct ResolvedOutput {
  OutputKind kind = OutputKind::kRegularFile;
  // kRegularFile: the file to create or replace (symlinks followed);
  // kStream: the path to open.
  std::filesystem::path path;
  int descriptor = -1;     // kDescriptor only
  bool replaces = false;   // kRegularFile: a file exists there now
  unsigned mode = 0;       // its permission bits, when it does
  bool is_socket = false;  // kStream: connect rather than open
};

// Follows `path` to what an output there writes (see above). Throws a usage
// Error for a folder or a block device, and an Error naming `path` when a
// link cannot be followed or the folder of a new file does not exist.
ResolvedOutput ResolveOutput(const std::filesystem::path& path);

// Calls write(p) with a temporary path p, then puts the finished file where
// `path` resolves to: renamed into place for a regular file, copied through
// for a stream or descriptor (p then lies in the temporary folder). If write
// throws, the temporary file is removed and the exception propagates; the
// output is left as it was.
void WriteAtomically(const std::filesystem::path& path,
                     const std::function<void(const std::filesystem::path&)>& write);

// Writes `text` to `path` by the rules above.
void WriteTextAtomically(const std::filesystem::path& path, std::string_view text);

// The same, where `target` "-" means standard output.
void WriteOutputText(const std::string& target, std::string_view text);

// Writes all of `bytes` to descriptor `fd`, retrying short writes and
// interruptions; throws an Error naming `name` on failure.
void WriteAllTo(int fd, std::string_view bytes, const std::string& name);

// Flushes the C and C++ standard output streams and reports whether
// everything written to standard output reached it; `why` gets the reason
// when not. The command line calls it before it exits.
bool FlushStandardOutput(std::string* why);

}  // namespace calib::io
