// Outputs never replace what they point at (io/include/calib/io/atomic_file.hpp,
// docs/robustness.md "Writing outputs"): regular files are replaced atomically,
// symlinks are followed, devices, FIFOs and sockets are written through, folders
// and block devices are refused, and a failed write exits 1 naming the output.
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include "calib/io/atomic_file.hpp"
#include "calib/io/detections_file.hpp"
#include "density_files.hpp"
#include "nuscenes_fixture.hpp"
#include "support.hpp"

namespace calib {
namespace {

namespace fs = std::filesystem;

std::string Q(const fs::path& p) { return "'" + p.string() + "'"; }

std::string Calib() { return std::string("'") + CALIB_BINARY + "'"; }

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

mode_t KindOf(const fs::path& p) {
  struct stat st {};
  REQUIRE(lstat(p.c_str(), &st) == 0);
  return st.st_mode & S_IFMT;
}

// A small detections file and a TS artefact fitted on it, shared by the cases.
struct Fixture {
  fs::path dir, data, artefact;
  fs::path features, with_queries, density_model;  // for the density commands
  std::string exported;  // `calib export --format json` of the artefact to a regular file
};

const Fixture& Setup() {
  static const Fixture f = [] {
    Fixture x;
    // One folder per process: ctest runs each case as its own process, in parallel.
    x.dir = test::TempDir("outputs-" + std::to_string(getpid()));
    x.data = x.dir / "d.h5";
    io::WriteDetections(x.data, test::SmallDetections(120));
    x.artefact = x.dir / "ts.json";
    const auto fit = test::RunCalib("fit --data " + Q(x.data) +
                                    " --task cls --method TS --scope global --thresholds 0.1 --out " +
                                    Q(x.artefact) + " --quiet");
    INFO(fit.output);
    REQUIRE(fit.exit_status == 0);
    const fs::path plain = x.dir / "plain.json";
    REQUIRE(test::RunCalib("export --artefact " + Q(x.artefact) + " --format json --out " + Q(plain)).exit_status == 0);
    x.exported = ReadAll(plain);
    REQUIRE(!x.exported.empty());
    const Detections d = test::SmallDetections(120);
    density::RowMatrixXf q(120, 2);
    std::vector<int> labels(120);
    for (int i = 0; i < 120; ++i) {
      labels[i] = d.label(i);
      q(i, 0) = static_cast<float>(d.label(i) + 0.01 * (i % 7));
      q(i, 1) = static_cast<float>(0.02 * (i % 5) - d.label(i));
    }
    x.features = x.dir / "features.h5";
    test::WriteFeatures(x.features, q, labels, d.class_names);
    x.with_queries = x.dir / "with-queries.h5";
    io::WriteDetections(x.with_queries, d);
    test::AddQueries(x.with_queries, q);
    x.density_model = x.dir / "model.h5";
    REQUIRE(test::RunCalib("density fit --features " + Q(x.features) + " --estimator gda --quiet --out " +
                           Q(x.density_model)).exit_status == 0);
    return x;
  }();
  return f;
}

std::string ExportTo(const fs::path& out) {
  return "export --artefact " + Q(Setup().artefact) + " --format json --out " + Q(out);
}

// Reads what one writer puts into FIFO `path` (opened before the writer).
class FifoReader {
 public:
  explicit FifoReader(const fs::path& path)
      : thread_([this, path] { text_ = ReadAll(path); }) {}
  std::string Take() {
    thread_.join();
    return text_;
  }

 private:
  std::string text_;
  std::thread thread_;
};

}  // namespace

TEST_CASE("a regular file output is replaced atomically and keeps its permission bits", "[outputs]") {
  const fs::path out = Setup().dir / "regular.json";
  { std::ofstream(out) << "old"; }
  REQUIRE(chmod(out.c_str(), 0640) == 0);
  const auto r = test::RunCalib(ExportTo(out));
  INFO(r.output);
  REQUIRE(r.exit_status == 0);
  CHECK(ReadAll(out) == Setup().exported);
  struct stat st {};
  REQUIRE(stat(out.c_str(), &st) == 0);
  CHECK((st.st_mode & 07777) == 0640);
  // No temporary file is left beside it.
  for (const auto& e : fs::directory_iterator(Setup().dir))
    CHECK(e.path().filename().string().find(".tmp-") == std::string::npos);
}

TEST_CASE("a symlink output stays a link and its target is written", "[outputs]") {
  const fs::path dir = Setup().dir / "links";
  fs::create_directories(dir);
  const fs::path target = dir / "target.json";
  { std::ofstream(target) << "old"; }
  // A relative chain: second -> first -> target.json.
  fs::create_symlink("target.json", dir / "first");
  fs::create_symlink("first", dir / "second");
  const auto r = test::RunCalib(ExportTo(dir / "second"));
  INFO(r.output);
  REQUIRE(r.exit_status == 0);
  CHECK(KindOf(dir / "second") == S_IFLNK);
  CHECK(KindOf(dir / "first") == S_IFLNK);
  CHECK(ReadAll(target) == Setup().exported);

  // A dangling link: its target is created.
  fs::create_symlink(dir / "new.json", dir / "dangling");
  REQUIRE(test::RunCalib(ExportTo(dir / "dangling")).exit_status == 0);
  CHECK(KindOf(dir / "dangling") == S_IFLNK);
  CHECK(ReadAll(dir / "new.json") == Setup().exported);

  // apply --out a link to its own --data updates the data file in place.
  const fs::path data = dir / "data.h5";
  fs::copy_file(Setup().data, data);
  fs::create_symlink("data.h5", dir / "data-link.h5");
  const auto applied = test::RunCalib("apply --data " + Q(data) + " --artefact " + Q(Setup().artefact) +
                                      " --threshold 0.1 --out " + Q(dir / "data-link.h5"));
  INFO(applied.output);
  REQUIRE(applied.exit_status == 0);
  CHECK(KindOf(dir / "data-link.h5") == S_IFLNK);
  CHECK(io::ReadDetections(data).score_calibrated.has_value());
}

TEST_CASE("a FIFO output is written through and stays a FIFO", "[outputs]") {
  const fs::path fifo = Setup().dir / "fifo";
  fs::remove(fifo);
  REQUIRE(mkfifo(fifo.c_str(), 0600) == 0);
  {
    FifoReader reader(fifo);
    const auto r = test::RunCalib(ExportTo(fifo));
    INFO(r.output);
    CHECK(r.exit_status == 0);
    CHECK(reader.Take() == Setup().exported);
  }
  CHECK(KindOf(fifo) == S_IFIFO);
  // An HDF5 output, made whole first, then copied through.
  FifoReader reader(fifo);
  const auto r = test::RunCalib("apply --data " + Q(Setup().data) + " --artefact " + Q(Setup().artefact) +
                                " --threshold 0.1 --out " + Q(fifo));
  INFO(r.output);
  CHECK(r.exit_status == 0);
  const fs::path received = Setup().dir / "from-fifo.h5";
  { std::ofstream(received, std::ios::binary) << reader.Take(); }
  CHECK(KindOf(fifo) == S_IFIFO);
  const Detections d = io::ReadDetections(received);
  REQUIRE(d.score_calibrated.has_value());
  CHECK(d.size() == 120);
}

TEST_CASE("device outputs are written through; folders and block devices are refused", "[outputs]") {
  const fs::path dir = Setup().dir / "devices";
  fs::create_directories(dir);
  fs::create_symlink("/dev/null", dir / "null-link");
  const auto r = test::RunCalib(ExportTo(dir / "null-link"));
  INFO(r.output);
  CHECK(r.exit_status == 0);
  CHECK(KindOf(dir / "null-link") == S_IFLNK);
  CHECK(KindOf("/dev/null") == S_IFCHR);
  const auto json = test::RunCalib("evaluate --data " + Q(Setup().data) + " --thresholds 0.1 --json " +
                                   Q(dir / "null-link"));
  CHECK(json.exit_status == 0);
  CHECK(KindOf("/dev/null") == S_IFCHR);

  const auto folder = test::RunCalib(ExportTo(dir));
  CHECK(folder.exit_status == 2);
  CHECK(folder.output.find("is a folder") != std::string::npos);

  // Device nodes of our own, where this process may make them (root).
  if (mknod((dir / "mynull").c_str(), S_IFCHR | 0666, makedev(1, 3)) == 0) {
    CHECK(test::RunCalib(ExportTo(dir / "mynull")).exit_status == 0);
    CHECK(KindOf(dir / "mynull") == S_IFCHR);
    // Loop device 250 is rarely attached; the refusal comes before any open.
    REQUIRE(mknod((dir / "myblock").c_str(), S_IFBLK | 0600, makedev(7, 250)) == 0);
    const auto block = test::RunCalib(ExportTo(dir / "myblock"));
    CHECK(block.exit_status == 2);
    CHECK(block.output.find("is a block device") != std::string::npos);
    CHECK(KindOf(dir / "myblock") == S_IFBLK);
  } else {
    WARN("mknod refused (not root): the device-node cases ran on /dev/null only");
  }
}

TEST_CASE("/dev/stdout and a link to /proc/self/fd/1 write to standard output", "[outputs]") {
  const auto direct = test::RunCalib(ExportTo("/dev/stdout"));
  CHECK(direct.exit_status == 0);
  CHECK(direct.output.find(Setup().exported) != std::string::npos);
  const fs::path link = Setup().dir / "stdout-link";
  fs::remove(link);
  fs::create_symlink("/proc/self/fd/1", link);
  const auto linked = test::RunCalib(ExportTo(link));
  INFO(linked.output);
  CHECK(linked.exit_status == 0);
  CHECK(linked.output.find(Setup().exported) != std::string::npos);
  CHECK(KindOf(link) == S_IFLNK);
}

TEST_CASE("a socket output is connected to and written through", "[outputs]") {
  const fs::path path = Setup().dir / "sock";
  fs::remove(path);
  const int listener = socket(AF_UNIX, SOCK_STREAM, 0);
  REQUIRE(listener >= 0);
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  std::snprintf(address.sun_path, sizeof address.sun_path, "%s", path.c_str());
  REQUIRE(bind(listener, reinterpret_cast<sockaddr*>(&address), sizeof address) == 0);
  REQUIRE(listen(listener, 1) == 0);
  std::string received;
  std::thread server([&] {
    const int peer = accept(listener, nullptr, nullptr);
    if (peer < 0) return;
    char buffer[4096];
    ssize_t n;
    while ((n = read(peer, buffer, sizeof buffer)) > 0) received.append(buffer, static_cast<size_t>(n));
    close(peer);
  });
  const auto r = test::RunCalib(ExportTo(path));
  server.join();
  close(listener);
  INFO(r.output);
  CHECK(r.exit_status == 0);
  CHECK(received == Setup().exported);
  CHECK(KindOf(path) == S_IFSOCK);
}

TEST_CASE("a failed write to standard output or to an output exits 1 naming it", "[outputs]") {
  const Fixture& f = Setup();
  const fs::path sweep = f.dir / "sweep";
  const std::string data = Q(f.data);
  // Every command that writes to standard output.
  const std::vector<std::string> commands = {
      "validate " + data,
      "evaluate --data " + data + " --thresholds 0.1",
      "evaluate --data " + data + " --thresholds 0.1 --json -",
      "fit --data " + data + " --task cls --method TS --scope global --thresholds 0.1 --out " +
          Q(f.dir / "full-fit.json"),
      "apply --data " + data + " --artefact " + Q(f.artefact) + " --threshold 0.1 --out " + Q(f.dir / "full-apply.h5"),
      "export --artefact " + Q(f.artefact) + " --format json --out -",
      "export --artefact " + Q(f.artefact) + " --format c-header --out " + Q(f.dir / "full.hpp"),
      "methods",
      "methods --tsv",
      "synth --out " + Q(f.dir / "full-synth") + " --samples 20 --shift-samples 10 --no-shift",
      "sweep --data " + data + " --methods cls:TS --scopes global --thresholds 0.1 --out " + Q(sweep),
      "report " + Q(sweep),
      "match --pred " + Q(test::NuScenesFixtureDir() / "ties.results.json") + " --gt " +
          Q(test::NuScenesFixtureDir() / "ties.gt.json") + " --out " + Q(f.dir / "full-match.h5"),
      "density fit --features " + Q(f.features) + " --estimator gda --out " + Q(f.dir / "full-density.h5"),
      "density score --model " + Q(f.density_model) + " --data " + Q(f.with_queries) + " --out " +
          Q(f.dir / "full-scored.h5"),
      "--help",
      "--version",
  };
  for (const std::string& command : commands) {
    INFO(command);
    const auto r = test::RunShell(Calib() + " " + command + " > /dev/full");
    INFO(r.output);
    CHECK(r.exit_status == 1);
    CHECK(r.output.find("calib: cannot write to standard output") != std::string::npos);
  }
  // Outputs named /dev/full.
  for (const std::string& command :
       {"evaluate --data " + data + " --thresholds 0.1 --json /dev/full", ExportTo("/dev/full"),
        "apply --data " + data + " --artefact " + Q(f.artefact) + " --threshold 0.1 --out /dev/full"}) {
    INFO(command);
    const auto r = test::RunCalib(command);
    INFO(r.output);
    CHECK(r.exit_status == 1);
    CHECK(r.output.find("/dev/full: cannot write") != std::string::npos);
  }
  CHECK(KindOf("/dev/full") == S_IFCHR);
}

}  // namespace calib
