// Times the JavaScript peer parsers on real MMD / BVH files, so their figures
// can be printed beside odoru's own Google Benchmark results.
//
//   node peers.mjs [--json] [--min-time SECONDS] [--left-to-right] [FILE...]
//
// With no FILE arguments it takes every mmd/*.vmd, mmd/*.pmx and bvh/*.bvh
// under $ODORU_DATA, or ../../../../shared/data relative to this script.
//
// Peers:
//   .vmd  mmd-parser  Parser#parseVmd(arrayBuffer, leftToRight)
//   .pmx  mmd-parser  Parser#parsePmx(arrayBuffer, leftToRight)
//   .bvh  three       new BVHLoader().parse(text)
// leftToRight is false unless --left-to-right is given. MMDLoader itself passes
// true, which adds mmd-parser's z-flip pass over the parsed result on top of
// the parse; false times the parse alone.
//
// Timed: only the parse call. Not timed: reading the file (done once, up
// front), copying it into its own ArrayBuffer, and for BVH decoding the bytes
// to a string (also done once, up front). Garbage collection that a parse
// triggers falls inside the timed region, as it would in real use.

import { readFileSync, readdirSync } from 'node:fs';
import { basename, extname, join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';

import { Parser } from 'mmd-parser';
// BVHLoader only needs three's math/animation classes; it touches no DOM when
// parse() is called directly (load() would use FileLoader/fetch), so nothing
// is stubbed.
import { BVHLoader } from 'three/examples/jsm/loaders/BVHLoader.js';

const here = dirname(fileURLToPath(import.meta.url));

function packageVersion(name) {
	try {
		const pkg = JSON.parse(readFileSync(join(here, 'node_modules', name, 'package.json'), 'utf8'));
		return pkg.version;
	} catch {
		return '?';
	}
}

const MMD_PARSER = `mmd-parser@${packageVersion('mmd-parser')}`;
const THREE = `three@${packageVersion('three')}`;

// ---- command line --------------------------------------------------------

function usage(message) {
	if (message) console.error(`peers.mjs: ${message}`);
	console.error('usage: node peers.mjs [--json] [--min-time SECONDS] [--left-to-right] [FILE...]');
	process.exit(2);
}

let json = false;
let minTime = 1.0;
let leftToRight = false;
const files = [];

const argv = process.argv.slice(2);
for (let i = 0; i < argv.length; i++) {
	const a = argv[i];
	if (a === '--json') json = true;
	else if (a === '--left-to-right') leftToRight = true;
	else if (a === '--min-time' || a.startsWith('--min-time=')) {
		const v = a.includes('=') ? a.slice(a.indexOf('=') + 1) : argv[++i];
		minTime = Number(v);
		if (!(minTime > 0)) usage(`bad --min-time value: ${v}`);
	} else if (a === '--help' || a === '-h') usage();
	else if (a.startsWith('--')) usage(`unknown option ${a}`);
	else files.push(a);
}

if (files.length === 0) {
	const dataDir = process.env.ODORU_DATA || join(here, '..', '..', '..', '..', 'shared', 'data');
	for (const [sub, ext] of [['mmd', '.vmd'], ['mmd', '.pmx'], ['bvh', '.bvh']]) {
		let names;
		try {
			names = readdirSync(join(dataDir, sub));
		} catch (e) {
			console.error(`peers.mjs: cannot list ${join(dataDir, sub)}: ${e.message}`);
			process.exit(1);
		}
		for (const n of names.sort()) {
			if (extname(n).toLowerCase() === ext) files.push(join(dataDir, sub, n));
		}
	}
	if (files.length === 0) {
		console.error(`peers.mjs: no .vmd/.pmx/.bvh files under ${dataDir}`);
		process.exit(1);
	}
}

// ---- peers ---------------------------------------------------------------

// Each entry turns the file's bytes into the input the parser takes (not
// timed) and returns the function that is timed.
const peers = {
	'.vmd': {
		name: `${MMD_PARSER} parseVmd`,
		prepare(bytes) {
			const ab = toArrayBuffer(bytes);
			const parser = new Parser();
			return () => parser.parseVmd(ab, leftToRight);
		},
	},
	'.pmx': {
		name: `${MMD_PARSER} parsePmx`,
		prepare(bytes) {
			const ab = toArrayBuffer(bytes);
			const parser = new Parser();
			return () => parser.parsePmx(ab, leftToRight);
		},
	},
	'.bvh': {
		name: `${THREE} BVHLoader`,
		prepare(bytes) {
			// Decoded once here, as FileLoader would hand it over; not timed.
			const text = new TextDecoder('utf-8').decode(bytes);
			const loader = new BVHLoader();
			return () => loader.parse(text);
		},
	},
};

// A Buffer from readFileSync may be a view into a larger pooled ArrayBuffer;
// give the parser an ArrayBuffer holding exactly the file.
function toArrayBuffer(bytes) {
	const ab = new ArrayBuffer(bytes.byteLength);
	new Uint8Array(ab).set(bytes);
	return ab;
}

function errorMessage(e) {
	if (e instanceof Error) return `${e.name}: ${e.message}`;
	return String(e); // mmd-parser throws plain strings
}

// ---- timing --------------------------------------------------------------

let sink = 0; // keeps each result observably used

function seconds(fromNs, toNs) {
	return Number(toNs - fromNs) / 1e9;
}

function measure(fn) {
	// Warm-up: at least 3 calls and ~0.2 s, so the JIT has settled. The first
	// call also surfaces a parser error before any timing starts.
	const warmTarget = Math.min(0.2, minTime / 5);
	let warmCalls = 0;
	const w0 = process.hrtime.bigint();
	let w1 = w0;
	while (warmCalls < 3 || seconds(w0, w1) < warmTarget) {
		const r = fn();
		sink ^= r ? 1 : 0;
		warmCalls++;
		w1 = process.hrtime.bigint();
	}

	// Timed run: calls in batches of ~10 ms so reading the clock costs
	// nothing measurable even for tiny files, until minTime has passed.
	const perCall = seconds(w0, w1) / warmCalls;
	const batch = Math.max(1, Math.round(0.01 / Math.max(perCall, 1e-9)));
	let iterations = 0;
	const t0 = process.hrtime.bigint();
	let t1 = t0;
	do {
		for (let i = 0; i < batch; i++) {
			const r = fn();
			sink ^= r ? 1 : 0;
		}
		iterations += batch;
		t1 = process.hrtime.bigint();
	} while (seconds(t0, t1) < minTime);

	return { iterations, total: seconds(t0, t1) };
}

// ---- run -----------------------------------------------------------------

function formatTime(s) {
	if (s < 1e-3) return `${(s * 1e6).toFixed(2)} us`;
	if (s < 1) return `${(s * 1e3).toFixed(3)} ms`;
	return `${s.toFixed(3)} s`;
}

const rows = [];
const line = (parser, file, bytes, rest) =>
	console.log(`${parser.padEnd(28)} ${file.padEnd(58)} ${String(bytes).padStart(9)}  ${rest}`);

if (!json) {
	console.log(`# node ${process.version}, leftToRight=${leftToRight}, min time ${minTime} s per file`);
	line('parser', 'file', 'bytes', `${'iterations'.padStart(10)} ${'time/parse'.padStart(12)} ${'MB/s'.padStart(9)}`);
}

for (const path of files) {
	const file = basename(path);
	const ext = extname(path).toLowerCase();
	const peer = peers[ext];
	const row = {
		parser: peer ? peer.name : '-',
		file,
		bytes: 0,
		iterations: 0,
		seconds_per_parse: null,
		mb_per_s: null,
		error: null,
	};
	try {
		const bytes = readFileSync(path);
		row.bytes = bytes.byteLength;
		if (!peer) throw new Error(`no peer parser for "${ext}" files`);
		const fn = peer.prepare(bytes);
		const { iterations, total } = measure(fn);
		row.iterations = iterations;
		row.seconds_per_parse = total / iterations;
		row.mb_per_s = row.bytes / 1e6 / row.seconds_per_parse;
	} catch (e) {
		row.error = errorMessage(e);
	}
	rows.push(row);
	if (!json) {
		if (row.error !== null) line(row.parser, file, row.bytes, `error: ${row.error}`);
		else
			line(row.parser, file, row.bytes,
				`${String(row.iterations).padStart(10)} ${formatTime(row.seconds_per_parse).padStart(12)} ${row.mb_per_s.toFixed(2).padStart(9)}`);
	}
}

if (json) console.log(JSON.stringify(rows, null, 2));
if (sink === 2) console.log(''); // never true; makes sink live
