// libFuzzer harness: the HDF5 detections reader on in-memory file images.
// The guarded child of the CLI is off (Preflight::kNone): the reader runs in
// this harness's own code, so the fuzzer sees calib's faults.
//
// libhdf5 1.10 (Debian's, not instrumented) faults on some corrupt images by
// itself; the CLI survives those by reading in a guarded child. In-process
// such a fault ends the run, and libFuzzer's -fork mode restarts so often that
// it manages a few executions a second. With CALIB_FUZZ_FORK=1 each input is
// read in a forked child instead: the child's coverage counters are copied
// back through shared memory (so the search stays guided), and a child that
// dies is not a finding of this run: its input is written to
// $CALIB_FUZZ_CHILD_FAULTS/ for triage (scripts/fuzz-triage.sh replays each in
// process and names the library its faulting frame is in). An Error other
// than invalid data is a finding in both modes.
#include <elf.h>
#include <fcntl.h>
#include <link.h>
#include <sys/mman.h>
#include <sys/time.h>
#include <sanitizer/common_interface_defs.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "calib/error.hpp"
#include "calib/io/detections_file.hpp"

namespace {

// libFuzzer's inline 8-bit counters (section __sancov_cntrs), found in this
// executable's ELF section headers: naming __start___sancov_cntrs in code
// stops clang's module constructor from registering the counters at all.
struct Counters {
  std::uint8_t* begin = nullptr;
  std::size_t size = 0;
};

int FirstObjectBase(dl_phdr_info* info, std::size_t, void* out) {
  *static_cast<std::uintptr_t*>(out) = info->dlpi_addr;
  return 1;  // the executable comes first
}

Counters FindCounters() {
  Counters c;
  FILE* f = std::fopen("/proc/self/exe", "rb");
  if (f == nullptr) return c;
  Elf64_Ehdr eh{};
  std::vector<Elf64_Shdr> sections;
  std::vector<char> names;
  if (std::fread(&eh, sizeof eh, 1, f) == 1 && eh.e_shentsize == sizeof(Elf64_Shdr)) {
    sections.resize(eh.e_shnum);
    if (std::fseek(f, static_cast<long>(eh.e_shoff), SEEK_SET) == 0 &&
        std::fread(sections.data(), sizeof(Elf64_Shdr), sections.size(), f) == sections.size() &&
        eh.e_shstrndx < sections.size()) {
      const Elf64_Shdr& strings = sections[eh.e_shstrndx];
      names.resize(strings.sh_size + 1, '\0');
      if (std::fseek(f, static_cast<long>(strings.sh_offset), SEEK_SET) != 0 ||
          std::fread(names.data(), 1, strings.sh_size, f) != strings.sh_size)
        names.clear();
    }
  }
  std::fclose(f);
  std::uintptr_t base = 0;
  dl_iterate_phdr(FirstObjectBase, &base);
  for (const Elf64_Shdr& sh : sections) {
    if (names.empty() || sh.sh_name >= names.size()) continue;
    if (std::strcmp(names.data() + sh.sh_name, "__sancov_cntrs") == 0) {
      c.begin = reinterpret_cast<std::uint8_t*>(base + sh.sh_addr);
      c.size = sh.sh_size;
    }
  }
  return c;
}

// Child exit codes.
constexpr int kRead = 0, kInvalidData = 10, kOtherError = 11;

int ReadInProcess(const std::uint8_t* data, std::size_t size) {
  calib::io::ReadOptions options;
  options.preflight = calib::io::Preflight::kNone;
  options.chunk_rows = 64;  // several chunks even in small seeds
  try {
    calib::io::ReadDetectionsImage(data, size, "fuzz.h5", options);
  } catch (const calib::Error& e) {
    // Only invalid data is an acceptable rejection of a file.
    return e.code() == calib::ErrorCode::kInvalidData ? kInvalidData : kOtherError;
  }
  return kRead;
}

void SaveChildFault(const std::uint8_t* data, std::size_t size, int status) {
  const char* folder = std::getenv("CALIB_FUZZ_CHILD_FAULTS");
  if (folder == nullptr) return;
  char name[64];
  static unsigned long count = 0;
  std::snprintf(name, sizeof name, "/child-%d-%lu-%s%d", static_cast<int>(getpid()), count++,
                WIFSIGNALED(status) ? "sig" : "exit",
                WIFSIGNALED(status) ? WTERMSIG(status) : WEXITSTATUS(status));
  const std::string path = std::string(folder) + name;
  if (FILE* f = std::fopen(path.c_str(), "wb")) {
    std::fwrite(data, 1, size, f);
    std::fclose(f);
  }
}

int ReadInChild(const std::uint8_t* data, std::size_t size) {
  static const Counters found = FindCounters();
  const std::size_t counters = found.size;
  std::uint8_t* const live = found.begin;
  static std::uint8_t* shared = nullptr;
  if (shared == nullptr && counters > 0) {
    void* p = mmap(nullptr, counters, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) __builtin_trap();
    shared = static_cast<std::uint8_t*>(p);
  }
  const pid_t pid = fork();
  if (pid < 0) __builtin_trap();
  if (pid == 0) {
    // A sanitizer report in the child ends the child only: without this,
    // libFuzzer's death callback would write the input as a crash of the run.
    __sanitizer_set_death_callback(nullptr);
    // A hang in libhdf5 (one loops on a corrupt global heap) ends the child
    // after 1 s of its CPU time (SIGVTALRM, whose default action ends it;
    // libFuzzer's SIGALRM handler would report a timeout from the child).
    itimerval limit{};
    limit.it_value.tv_sec = 1;
    setitimer(ITIMER_VIRTUAL, &limit, nullptr);
    const int code = ReadInProcess(data, size);
    if (counters > 0) std::memcpy(shared, live, counters);
    _exit(code);
  }
  // A child that neither ends nor uses CPU (blocked on a lock another thread
  // of this process held at fork) is ended after 10 s of wall time.
  int status = 0;
  const auto start = std::chrono::steady_clock::now();
  for (;;) {
    const pid_t done = waitpid(pid, &status, WNOHANG);
    if (done == pid) break;
    if (std::chrono::steady_clock::now() - start > std::chrono::seconds(10)) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      break;
    }
    usleep(100);
  }
  if (WIFEXITED(status) && (WEXITSTATUS(status) == kRead || WEXITSTATUS(status) == kInvalidData ||
                            WEXITSTATUS(status) == kOtherError)) {
    for (std::size_t i = 0; i < counters; ++i)
      if (shared[i] > live[i]) live[i] = shared[i];
    return WEXITSTATUS(status);
  }
  SaveChildFault(data, size, status);
  return kInvalidData;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const bool fork_each = std::getenv("CALIB_FUZZ_FORK") != nullptr;
  const int code = fork_each ? ReadInChild(data, size) : ReadInProcess(data, size);
  if (code == kOtherError) __builtin_trap();
  return 0;
}
