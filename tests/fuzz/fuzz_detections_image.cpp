// libFuzzer harness: the HDF5 detections reader on in-memory file images.
// The guarded child of the CLI is off (Preflight::kNone): the reader runs in
// this harness's own code, so the fuzzer sees calib's faults.
//
// libhdf5 1.10 (Debian's, not instrumented) faults on some corrupt images by
// itself; the CLI survives those by reading in a guarded child. In-process
// such a fault ends the run, and libFuzzer's -fork mode restarts so often that
// it manages a few executions a second. With CALIB_FUZZ_FORK=1 the inputs are
// read in a forked worker process instead: the worker's coverage counters are
// copied back through shared memory after each input (so the search stays
// guided), and a worker that dies is not a finding of this run: its input is
// written to $CALIB_FUZZ_CHILD_FAULTS/ for triage (scripts/fuzz-triage.sh
// replays each in process and names the library its faulting frame is in), and
// the next input starts a new worker. An Error other than invalid data is a
// finding in both modes.
#include <dlfcn.h>
#include <elf.h>
#include <execinfo.h>
#include <fcntl.h>
#include <link.h>
#include <poll.h>
#include <sys/mman.h>
#include <sys/time.h>
#include <ucontext.h>
#include <sanitizer/common_interface_defs.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <initializer_list>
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

// The fault's input goes to $CALIB_FUZZ_CHILD_FAULTS/child-<pid>-<n>-<how>-<where>,
// <where> being the worker's own verdict (FaultSite below) or "unknown".
void SaveChildFault(const std::uint8_t* data, std::size_t size, int status, const char* where) {
  const char* folder = std::getenv("CALIB_FUZZ_CHILD_FAULTS");
  if (folder == nullptr) return;
  char name[96];
  static unsigned long count = 0;
  std::snprintf(name, sizeof name, "/child-%d-%lu-%s%d-%s", static_cast<int>(getpid()), count++,
                WIFSIGNALED(status) ? "sig" : "exit",
                WIFSIGNALED(status) ? WTERMSIG(status) : WEXITSTATUS(status), where);
  const std::string path = std::string(folder) + name;
  if (FILE* f = std::fopen(path.c_str(), "wb")) {
    std::fwrite(data, 1, size, f);
    std::fclose(f);
  }
}

// The worker: a child forked once that reads input after input until it dies
// or retires. A fork of this ASan process costs tens of milliseconds in this
// virtual machine, so one fork per input ran about 10 inputs a second; the
// worker pays it only when a child dies (a few inputs in a hundred) or every
// kWorkerInputs inputs (so that libhdf5 state a corrupt file left behind in a
// worker cannot accumulate for long).
constexpr std::size_t kMaxInput = 1 << 20;  // above fuzz.sh's -max_len
constexpr unsigned kWorkerInputs = 2000;

struct Shared {
  std::size_t size = 0;
  char where[16] = {};  // the dying worker's verdict: "libhdf5" or "calib"
  std::uint8_t data[kMaxInput];
};

Shared* worker_shared = nullptr;  // the worker's view, for its signal handler

// Whose code a fault signal (or the CPU limit's SIGPROF) interrupted: the
// first frame of the interrupted stack outside the C and C++ runtimes and the
// sanitizer and libFuzzer runtimes is in libhdf5 (its C or C++ library) or in
// this executable (calib's code, or the harness). Triage then replays only
// the faults not already libhdf5's, since a replay under ASan with symbols
// takes about a second each and the worker dies on a few percent of the
// mutations. "calib" here is a suspicion, not a finding:
// scripts/fuzz-triage.sh replays it.
const char* FaultSite(void* interrupted) {
  void* frames[48];
  const int n = backtrace(frames, 48);
  int first = 0;  // the handler's own frames and the signal trampoline come first
  for (int i = 0; i < n; ++i)
    if (frames[i] == interrupted) first = i;
  for (int i = first; i < n; ++i) {
    Dl_info info{};
    if (dladdr(frames[i], &info) == 0 || info.dli_fname == nullptr) continue;
    const char* file = info.dli_fname;
    if (std::strstr(file, "libhdf5") != nullptr) return "libhdf5";
    if (std::strstr(file, "libc.so") != nullptr || std::strstr(file, "libstdc++") != nullptr ||
        std::strstr(file, "libgcc_s") != nullptr || std::strstr(file, "libm.so") != nullptr ||
        std::strstr(file, "ld-linux") != nullptr)
      continue;
    // In the executable, only the sanitizer and libFuzzer runtimes export
    // symbols (the interceptors: memset, malloc, __asan_memset, ...); calib's
    // code and the harness export none, so dladdr names no symbol for them.
    // The runtimes' internal functions are not exported either: a CPU limit
    // that stops ASan's allocator (called by libhdf5) is called "calib", and
    // the replay decides.
    if (info.dli_sname != nullptr) continue;
    return "calib";
  }
  return "calib";
}

void RecordFaultAndDie(int signal_number, siginfo_t*, void* context) {
  // The unwinder may wait on a lock the interrupted code held (an exception
  // being thrown): then SIGALRM's default action ends the worker in 1 s.
  std::signal(SIGALRM, SIG_DFL);
  alarm(1);
  void* interrupted = reinterpret_cast<void*>(
      static_cast<ucontext_t*>(context)->uc_mcontext.gregs[REG_RIP]);
  if (worker_shared != nullptr)
    std::snprintf(worker_shared->where, sizeof worker_shared->where, "%s", FaultSite(interrupted));
  std::signal(signal_number, SIG_DFL);
  raise(signal_number);
}

struct Worker {
  pid_t pid = -1;
  int to_worker = -1;    // the parent writes one byte per input
  int from_worker = -1;  // the worker answers with its exit code
  unsigned inputs = 0;
};

// The worker's CPU limit per input: $CALIB_FUZZ_CPU_MS, 250 ms unless set.
// A read of the seeds takes about 1 ms (5 ms under ASan); inputs that make
// libhdf5 loop are 1-3 % of the mutations, and each costs the whole limit.
long WorkerCpuMilliseconds() {
  const char* text = std::getenv("CALIB_FUZZ_CPU_MS");
  const long ms = text != nullptr ? std::strtol(text, nullptr, 10) : 250;
  return ms > 0 ? ms : 250;
}

[[noreturn]] void WorkerLoop(int commands, int answers, Shared* input, std::uint8_t* shared_counters,
                             const Counters& counters) {
  // A sanitizer report in the worker ends the worker only: without this,
  // libFuzzer's death callback would write the input as a crash of the run.
  __sanitizer_set_death_callback(nullptr);
  // A fault signal ends the worker at once, after it has noted whose code
  // faulted. libFuzzer's handlers would print and symbolize a stack first,
  // about a second each, for faults that scripts/fuzz-triage.sh replays (and
  // symbolizes) when they are not libhdf5's.
  worker_shared = input;
  void* warm[1];
  backtrace(warm, 1);  // loads libgcc_s's unwinder now, not inside a handler
  struct sigaction record{};
  record.sa_sigaction = RecordFaultAndDie;
  record.sa_flags = SA_SIGINFO | SA_ONSTACK;
  sigemptyset(&record.sa_mask);
  for (const int fault : {SIGSEGV, SIGBUS, SIGILL, SIGFPE, SIGABRT, SIGPROF})
    sigaction(fault, &record, nullptr);
  const long cpu_ms = WorkerCpuMilliseconds();
  for (;;) {
    char command = 0;
    if (read(commands, &command, 1) != 1) _exit(0);  // the parent is gone
    if (counters.size > 0) std::memset(counters.begin, 0, counters.size);
    input->where[0] = '\0';
    // A hang in libhdf5 (one loops on a corrupt global heap) ends the worker
    // after cpu_ms of its CPU time, user and system (SIGPROF: a loop of huge
    // allocations spends its time in the kernel; libFuzzer's SIGALRM handler
    // would report a timeout from the child).
    itimerval limit{};
    limit.it_value.tv_sec = cpu_ms / 1000;
    limit.it_value.tv_usec = (cpu_ms % 1000) * 1000;
    setitimer(ITIMER_PROF, &limit, nullptr);
    const char code = static_cast<char>(ReadInProcess(input->data, input->size));
    itimerval off{};
    setitimer(ITIMER_PROF, &off, nullptr);
    if (counters.size > 0) std::memcpy(shared_counters, counters.begin, counters.size);
    if (write(answers, &code, 1) != 1) _exit(0);
  }
}

void StopWorker(Worker& w, int* status) {
  if (w.pid < 0) return;
  close(w.to_worker);
  close(w.from_worker);
  kill(w.pid, SIGKILL);
  int s = 0;
  waitpid(w.pid, &s, 0);
  if (status != nullptr) *status = s;
  w = Worker{};
}

void StartWorker(Worker& w, Shared* input, std::uint8_t* shared_counters, const Counters& counters) {
  int commands[2], answers[2];
  if (pipe(commands) != 0 || pipe(answers) != 0) __builtin_trap();
  const pid_t pid = fork();
  if (pid < 0) __builtin_trap();
  if (pid == 0) {
    close(commands[1]);
    close(answers[0]);
    WorkerLoop(commands[0], answers[1], input, shared_counters, counters);
  }
  close(commands[0]);
  close(answers[1]);
  w.pid = pid;
  w.to_worker = commands[1];
  w.from_worker = answers[0];
  w.inputs = 0;
}

int ReadInChild(const std::uint8_t* data, std::size_t size) {
  static const Counters counters = FindCounters();
  static std::uint8_t* shared_counters = nullptr;
  static Shared* input = nullptr;
  static Worker worker;
  if (input == nullptr) {
    void* p = mmap(nullptr, sizeof(Shared) + counters.size, PROT_READ | PROT_WRITE,
                   MAP_SHARED | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) __builtin_trap();
    input = static_cast<Shared*>(p);
    shared_counters = static_cast<std::uint8_t*>(p) + sizeof(Shared);
    std::signal(SIGPIPE, SIG_IGN);  // a dead worker's pipe is an answer, not a signal
  }
  if (size > kMaxInput) return kInvalidData;
  if (worker.pid >= 0 && worker.inputs >= kWorkerInputs) StopWorker(worker, nullptr);
  if (worker.pid < 0) StartWorker(worker, input, shared_counters, counters);
  ++worker.inputs;
  input->size = size;
  std::memcpy(input->data, data, size);
  const char command = 1;
  char code = -1;
  bool answered = false;
  if (write(worker.to_worker, &command, 1) == 1) {
    // A worker that neither answers nor uses CPU (blocked on a lock) is ended
    // after 3 s of wall time (a read takes milliseconds); one that dies closes
    // its pipe (poll returns).
    pollfd wait_for{worker.from_worker, POLLIN, 0};
    if (poll(&wait_for, 1, 3000) == 1 && read(worker.from_worker, &code, 1) == 1) answered = true;
  }
  if (answered && (code == kRead || code == kInvalidData || code == kOtherError)) {
    for (std::size_t i = 0; i < counters.size; ++i)
      if (shared_counters[i] > counters.begin[i]) counters.begin[i] = shared_counters[i];
    return code;
  }
  int status = 0;
  StopWorker(worker, &status);
  SaveChildFault(data, size, status, input->where[0] != '\0' ? input->where : "unknown");
  return kInvalidData;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const bool fork_each = std::getenv("CALIB_FUZZ_FORK") != nullptr;
  const int code = fork_each ? ReadInChild(data, size) : ReadInProcess(data, size);
  if (code == kOtherError) __builtin_trap();
  return 0;
}
