// Runs ONNX models in onnxruntime (npm's onnxruntime-node, CPU) for the
// ONNX export tests: node run_models.js JOBS.json. Each job names a model,
// its inputs (raw little-endian files with a dtype and a shape) and where to
// write each output (raw float32). Prints one line per job: its outputs'
// names, shapes and element types, and the run's wall time.
'use strict';
const fs = require('fs');
const ort = require('onnxruntime-node');

const kArrays = { float32: Float32Array, float64: Float64Array, int64: BigInt64Array, int32: Int32Array };

function readTensor(spec) {
  const bytes = fs.readFileSync(spec.file);
  const Type = kArrays[spec.dtype];
  if (!Type) throw new Error(`${spec.file}: unknown dtype ${spec.dtype}`);
  const copy = new Uint8Array(bytes.byteLength);  // aligned for the typed array
  copy.set(bytes);
  return new ort.Tensor(spec.dtype, new Type(copy.buffer), spec.shape);
}

async function main() {
  const jobs = JSON.parse(fs.readFileSync(process.argv[2], 'utf8'));
  for (const job of jobs) {
    const options = { graphOptimizationLevel: job.optimization || 'all' };
    if (job.threads) options.intraOpNumThreads = job.threads;  // benchmarks: one thread, as the runtime
    const session = await ort.InferenceSession.create(job.model, options);
    const feeds = {};
    for (const [name, spec] of Object.entries(job.inputs)) feeds[name] = readTensor(spec);
    const repeats = job.repeats || 1;
    const seconds = [];
    let results;
    for (let r = 0; r < repeats; ++r) {
      const start = process.hrtime.bigint();
      results = await session.run(feeds);
      seconds.push(Number(process.hrtime.bigint() - start) / 1e9);
    }
    const described = [];
    for (const [name, file] of Object.entries(job.outputs || {})) {
      const t = results[name];
      if (!t) throw new Error(`${job.model}: no output named ${name}`);
      fs.writeFileSync(file, Buffer.from(t.data.buffer, t.data.byteOffset, t.data.byteLength));
      described.push({ name, dims: t.dims, type: t.type });
    }
    console.log(JSON.stringify({ model: job.model, outputs: described, seconds,
                                 inputs: session.inputNames, output_names: session.outputNames }));
  }
}

main().catch((e) => { console.error(`run_models.js: ${e.message}`); process.exit(1); });
