#include <sys/stat.h>

#include <catch2/catch.hpp>
#include <fstream>
#include <random>
#include <thread>

#include "../io/src/sha256_engine.hpp"
#include "../io/src/sha256_ni.hpp"
#include "calib/error.hpp"
#include "calib/io/background_sha256.hpp"
#include "calib/io/detections_file.hpp"
#include "calib/io/sha256.hpp"
#include "support.hpp"

TEST_CASE("SHA-256 of the FIPS 180-2 test messages", "[sha256]") {
  using calib::io::Sha256Hex;
  CHECK(Sha256Hex("") == "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  CHECK(Sha256Hex("abc") == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  CHECK(Sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq") ==
        "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  CHECK(Sha256Hex(std::string(1000000, 'a')) ==
        "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST_CASE("a read with its hash gives the detections and the file's digest", "[sha256][io]") {
  const std::string path = std::string(CALIB_GOLDEN_DIR) + "/noreg.h5";
  // Sha256OfFile is checked above; the literal is coreutils' sha256sum of the
  // committed file.
  const std::string expected = calib::io::Sha256OfFile(path);
  CHECK(expected == "cfe59bb3ae77e0cd4527f474e5f8960b1c0fb9a28c0736f6222c337119a70adb");
  for (const auto preflight : {calib::io::Preflight::kGuardedChild, calib::io::Preflight::kNone}) {
    calib::io::ReadOptions options;
    options.preflight = preflight;
    const calib::io::HashedDetections read = calib::io::ReadAndHashDetections(path, options);
    const calib::Detections alone = calib::io::ReadDetections(path, options);
    CHECK(read.sha256 == expected);
    REQUIRE(read.detections.size() == alone.size());
    CHECK((read.detections.logit == alone.logit).all());
    CHECK((read.detections.label == alone.label).all());
  }
  // A file that is no detections file fails as the read does, not as a hash.
  try {
    calib::io::ReadAndHashDetections(std::string(CALIB_GOLDEN_DIR) + "/metric_cases.json");
    FAIL("a JSON file was read as detections");
  } catch (const calib::Error& e) {
    CHECK(e.code() == calib::ErrorCode::kInvalidData);
  }
}

TEST_CASE("a hash left running past the read gives the same digest", "[sha256][io]") {
  const std::string path = std::string(CALIB_GOLDEN_DIR) + "/noreg.h5";
  // coreutils' sha256sum of the committed file, as above.
  const std::string expected = "cfe59bb3ae77e0cd4527f474e5f8960b1c0fb9a28c0736f6222c337119a70adb";
  for (const auto preflight : {calib::io::Preflight::kGuardedChild, calib::io::Preflight::kNone}) {
    calib::io::ReadOptions options;
    options.preflight = preflight;
    std::unique_ptr<calib::io::BackgroundSha256> hash;
    const calib::Detections d = calib::io::ReadDetectionsHashingBeside(path, options, &hash);
    REQUIRE(hash != nullptr);
    // A second guarded read while the hash may still run: its fork waits
    // for the hash (no thread at a fork) and reads the same rows.
    const calib::Detections again = calib::io::ReadDetections(path, options);
    CHECK(hash->Get() == expected);
    REQUIRE(d.size() == again.size());
    CHECK((d.logit == again.logit).all());
  }
  // A file that cannot be read fails at Get(), naming it.
  calib::io::BackgroundSha256 missing(calib::test::TempDir("background_sha") / "absent.h5");
  try {
    missing.Get();
    FAIL("a missing file was hashed");
  } catch (const calib::Error& e) {
    CHECK_THAT(e.what(), Catch::Contains("absent.h5") && Catch::Contains("cannot open to hash it"));
  }
}

TEST_CASE("SHA-256 on the SHA extensions agrees with libcrypto", "[sha256]") {
  using calib::io::detail::Sha256Engine;
  using calib::io::detail::Sha256HexWith;
  if (!calib::io::detail::CpuHasShaNi()) {
    WARN("this CPU has no SHA extensions: only libcrypto is used, and checked above");
    return;
  }
  std::mt19937 rng(11);
  std::string bytes(5000, '\0');
  for (char& c : bytes) c = static_cast<char>(rng());
  // Every length around the padding's boundaries (55, 56, 63, 64 bytes of
  // the last block) and a few longer ones.
  for (size_t n = 0; n <= 300; ++n) {
    const std::string_view part(bytes.data(), n);
    INFO("length " << n);
    CHECK(Sha256HexWith(Sha256Engine::kShaNi, part) == Sha256HexWith(Sha256Engine::kLibcrypto, part));
  }
  for (size_t n : {1000, 4095, 4096, 4097, 5000}) {
    const std::string_view part(bytes.data(), n);
    CHECK(Sha256HexWith(Sha256Engine::kShaNi, part) == Sha256HexWith(Sha256Engine::kLibcrypto, part));
  }
}

TEST_CASE("a file's SHA-256, regular or a FIFO, agrees with libcrypto's of its bytes", "[sha256]") {
  const auto dir = calib::test::TempDir("sha256_files");
  std::mt19937 rng(5);
  // Empty, under a block, and many read buffers with a partial last one.
  for (const size_t size : {size_t{0}, size_t{100}, (size_t{8} << 20) + 12345}) {
    std::string bytes(size, '\0');
    for (char& c : bytes) c = static_cast<char>(rng());
    const auto path = dir / ("f" + std::to_string(size));
    std::ofstream(path, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(size));
    CHECK(calib::io::Sha256OfFile(path) ==
          calib::io::detail::Sha256HexWith(calib::io::detail::Sha256Engine::kLibcrypto, bytes));
  }
  // A FIFO: read until its writer closes it.
  const auto fifo = dir / "fifo";
  std::filesystem::remove(fifo);
  REQUIRE(mkfifo(fifo.c_str(), 0600) == 0);
  const std::string message(3 << 20, 'q');
  std::thread writer([&] { std::ofstream(fifo, std::ios::binary) << message; });
  const std::string digest = calib::io::Sha256OfFile(fifo);
  writer.join();
  CHECK(digest == calib::io::detail::Sha256HexWith(calib::io::detail::Sha256Engine::kLibcrypto, message));
}
