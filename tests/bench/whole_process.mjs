// Whole-process figures of issue 14, all in one run on one machine: `odoru inspect` and
// `odoru convert` timed from process start to exit, beside the JavaScript peers' parse call alone
// (node/peers.mjs: mmd-parser's parseVmd, three.js's BVHLoader#parse) on the same files.
//
//   node tests/bench/whole_process.mjs BUILD_DIR [--runs N] [--min-time SECONDS]
//
// Needs `npm ci` in tests/bench/node. The inputs are made by BUILD_DIR/tests/bench/
// odoru_make_long_inputs from ../shared/data into BUILD_DIR/long-inputs (once). Each odoru figure
// is the fastest of N runs (default 5): the machine's noise only ever adds time.
import { execFileSync, spawnSync } from 'node:child_process';
import { existsSync, mkdtempSync, rmSync } from 'node:fs';
import { cpus, tmpdir } from 'node:os';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const build = process.argv[2];
if (!build) {
  console.error('usage: node tests/bench/whole_process.mjs BUILD_DIR [--runs N] [--min-time SECONDS]');
  process.exit(2);
}
const option = (name, fallback) => {
  const i = process.argv.indexOf(name);
  return i > 0 ? process.argv[i + 1] : fallback;
};
const runs = Number(option('--runs', '5'));
const minTime = option('--min-time', '2');
const data = process.env.ODORU_DATA || join(here, '..', '..', '..', 'shared', 'data');
const odoru = join(build, 'cli', 'odoru');
const inputs = join(build, 'long-inputs');
if (!existsSync(join(inputs, 'perfume_x20.bvh'))) {
  process.stdout.write(execFileSync(join(build, 'tests/bench/odoru_make_long_inputs'), [inputs], { encoding: 'utf8' }));
}
const model = join(data, 'mmd', 'MMD-Blender__blender_mmd_tools__hatsune_miku.pmx');
const scratch = mkdtempSync(join(tmpdir(), 'odoru-whole-'));

// Fastest wall time of `runs` runs of odoru with these arguments, in seconds.
function fastest(args) {
  let best = Infinity;
  for (let i = 0; i < runs; i++) {
    const t0 = process.hrtime.bigint();
    const r = spawnSync(odoru, args, { stdio: ['ignore', 'ignore', 'pipe'] });
    const t = Number(process.hrtime.bigint() - t0) / 1e9;
    if (r.status !== 0) throw new Error(`odoru ${args.join(' ')} exited ${r.status}: ${r.stderr}`);
    best = Math.min(best, t);
  }
  return best;
}

const peerFiles = ['long_dance.vmd', 'perfume_x1.bvh', 'perfume_x4.bvh', 'perfume_x9.bvh', 'perfume_x20.bvh'];
const peers = new Map();
for (const p of JSON.parse(execFileSync('node', [join(here, 'node/peers.mjs'), '--json', '--min-time', minTime,
  ...peerFiles.map((f) => join(inputs, f))], { encoding: 'utf8', maxBuffer: 1 << 26 }))) {
  peers.set(p.file.split('/').pop(), p);
}

console.log(`# ${cpus()[0]?.model ?? 'unknown CPU'}, ${cpus().length} cores, node ${process.version}; ` +
  `odoru: fastest of ${runs} whole-process runs; peers: mean parse call, ${minTime} s per file`);
const pad = (s, n) => String(s).padEnd(n);
const ms = (s) => `${(s * 1e3).toFixed(1)} ms`.padStart(11);
console.log(pad('what', 64) + 'odoru'.padStart(11) + pad('  peer (parse only)', 34) + 'peer'.padStart(11) + 'ratio'.padStart(8));
const row = (what, ours, file) => {
  const p = peers.get(file);
  const theirs = p && !p.error ? p.seconds_per_parse : null;
  console.log(pad(what, 64) + ms(ours) + pad(`  ${p ? p.parser : '-'}`, 34) + (theirs ? ms(theirs) : '-'.padStart(11)) +
    (theirs ? `${(theirs / ours).toFixed(1)}x`.padStart(8) : ''));
};

for (const file of ['long_dance.vmd', 'perfume_x20.bvh']) {
  row(`inspect ${file} (${(peers.get(file)?.bytes / 1e6).toFixed(1)} MB)`, fastest(['inspect', join(inputs, file)]), file);
}
const perFrame = [];
for (const [times, frames] of [[1, 1300], [4, 5200], [9, 11700]]) {
  const file = `perfume_x${times}.bvh`;
  const t = fastest(['convert', join(inputs, file), '--model', model, '--style', 'happy', '-o',
    join(scratch, `x${times}.vmd`), '--force']);
  perFrame.push([times, (t / frames) * 1e6]);
  row(`convert ${file} --style happy (beat keys) on hatsune_miku.pmx`, t, file);
}
console.log('time per source frame: ' + perFrame.map(([k, us]) => `${k}x ${us.toFixed(1)} us`).join(', ') +
  `; 9x / 1x = ${(perFrame[2][1] / perFrame[0][1]).toFixed(2)}`);
rmSync(scratch, { recursive: true, force: true });
