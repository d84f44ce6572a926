// What a read spends besides libhdf5's bookkeeping: inflating chunks and
// hashing the file, each beside the code it replaced (libhdf5's zlib filter,
// libcrypto), in one run.
#include <benchmark/benchmark.h>
#include <hdf5.h>
#include <zlib.h>

#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "../io/src/deflate_filter.hpp"
#include "../io/src/sha256_engine.hpp"
#include "../io/src/sha256_ni.hpp"

extern "C" {
extern const H5Z_class2_t H5Z_DEFLATE[1];  // libhdf5's own deflate filter
}

namespace {

// A chunk as calib synth writes one: 65,536 float32 values, shuffled into
// byte planes, deflated at level 4 (ratio about 1.1, like logit's).
std::vector<unsigned char> CompressedChunk() {
  std::mt19937 rng(3);
  std::normal_distribution<float> normal(0.0f, 3.0f);
  const size_t n = 65536;
  std::vector<unsigned char> planes(n * 4);
  for (size_t i = 0; i < n; ++i) {
    const float v = normal(rng);
    unsigned char b[4];
    std::memcpy(b, &v, 4);
    for (int k = 0; k < 4; ++k) planes[k * n + i] = b[k];
  }
  uLongf size = compressBound(static_cast<uLong>(planes.size()));
  std::vector<unsigned char> out(size);
  compress2(out.data(), &size, planes.data(), static_cast<uLong>(planes.size()), 4);
  out.resize(size);
  return out;
}

// One inflation by a filter function, as libhdf5 calls it: the compressed
// chunk in a buffer of its own size, replaced by the output.
void Inflate(benchmark::State& state, H5Z_func_t filter) {
  const std::vector<unsigned char> chunk = CompressedChunk();
  const unsigned level[1] = {4};
  for (auto _ : state) {
    size_t buf_size = chunk.size();
    void* buf = H5allocate_memory(buf_size, false);
    std::memcpy(buf, chunk.data(), chunk.size());
    const size_t out = filter(H5Z_FLAG_REVERSE, 1, level, chunk.size(), &buf_size, &buf);
    benchmark::DoNotOptimize(out);
    H5free_memory(buf);
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * 65536 * 4);
}

void BM_InflateChunk_Libhdf5Zlib(benchmark::State& state) { Inflate(state, H5Z_DEFLATE->filter); }
void BM_InflateChunk_Libdeflate(benchmark::State& state) {
  Inflate(state, &calib::io::detail::DeflateFilter);
}
BENCHMARK(BM_InflateChunk_Libhdf5Zlib)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_InflateChunk_Libdeflate)->Unit(benchmark::kMicrosecond);

void Hash(benchmark::State& state, calib::io::detail::Sha256Engine engine) {
  std::string bytes(size_t{8} << 20, '\0');
  std::mt19937 rng(9);
  for (char& c : bytes) c = static_cast<char>(rng());
  if (engine == calib::io::detail::Sha256Engine::kShaNi && !calib::io::detail::CpuHasShaNi()) {
    state.SkipWithError("this CPU has no SHA extensions");
    return;
  }
  for (auto _ : state) benchmark::DoNotOptimize(calib::io::detail::Sha256HexWith(engine, bytes));
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * bytes.size()));
}

void BM_Sha256_8MiB_ShaNi(benchmark::State& state) {
  Hash(state, calib::io::detail::Sha256Engine::kShaNi);
}
void BM_Sha256_8MiB_Libcrypto(benchmark::State& state) {
  Hash(state, calib::io::detail::Sha256Engine::kLibcrypto);
}
BENCHMARK(BM_Sha256_8MiB_ShaNi)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Sha256_8MiB_Libcrypto)->Unit(benchmark::kMillisecond);

}  // namespace
