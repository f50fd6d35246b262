// Runs odoru's reader benchmarks and the JavaScript peers (node/peers.mjs) on the same real files
// in one run and prints them side by side with the ratio odoru / peer.
//
//   node tests/bench/compare.mjs BUILD_DIR [--min-time SECONDS]
//
// Needs `npm ci` in tests/bench/node first. MB/s are 1e6 bytes per second of parse time.
import { execFileSync } from 'node:child_process';
import { readFileSync } from 'node:fs';
import { cpus } from 'node:os';
import { basename, dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const build = process.argv[2];
if (!build) {
  console.error('usage: node tests/bench/compare.mjs BUILD_DIR [--min-time SECONDS]');
  process.exit(2);
}
const minIndex = process.argv.indexOf('--min-time');
const minTime = minIndex > 0 ? process.argv[minIndex + 1] : '1';

const odoruJson = JSON.parse(execFileSync(join(build, 'tests/bench/odoru_bench'), [
  '--benchmark_format=json', `--benchmark_min_time=${minTime}`,
  '--benchmark_filter=_read/'], { encoding: 'utf8', maxBuffer: 1 << 26 }));
const peerJson = JSON.parse(execFileSync('node', [join(here, 'node/peers.mjs'), '--json',
  '--min-time', minTime], { encoding: 'utf8', maxBuffer: 1 << 26 }));

const ours = new Map();
for (const b of odoruJson.benchmarks) {
  const [kind, file] = b.name.split('/');
  ours.set(file, { kind, mbps: b.bytes_per_second / 1e6, error: b.error_message });
}

const model = cpus()[0]?.model ?? 'unknown CPU';
console.log(`# ${model}, ${cpus().length} cores, node ${process.version}, min time ${minTime} s`);
const pad = (s, n) => String(s).padEnd(n);
const num = (x) => (x == null ? '-' : x.toFixed(1)).padStart(10);
console.log(pad('file', 58) + pad('reader', 10) + 'odoru MB/s'.padStart(11) +
  pad('  peer', 30) + 'peer MB/s'.padStart(10) + 'ratio'.padStart(9));
for (const p of peerJson) {
  const o = ours.get(basename(p.file));
  const ratio = o && p.mb_per_s ? (o.mbps / p.mb_per_s).toFixed(1) + 'x' : '-';
  console.log(pad(basename(p.file), 58) + pad(o?.kind ?? '-', 10) + num(o?.mbps) + ' ' +
    pad('  ' + p.parser, 30) + (p.error ? ('rejects: ' + p.error).slice(0, 40) : num(p.mb_per_s)) +
    (p.error ? '' : ratio.padStart(9)));
}
