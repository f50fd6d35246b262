// Plays a VMD motion on a PMX/PMD model with three.js r171's own MMD runtime
// (MMDLoader's builders + MMDAnimationHelper + CCDIKSolver + GrantSolver),
// headless in node, and prints the world position of every bone per frame as
// JSON, in MMD coordinates. It is the independent reference odoru's C++
// evaluator is compared against.
//
//   node play.mjs MODEL.pmx|MODEL.pmd MOTION.vmd
//        [--frames 0,1,2,10..20 | --all] [--ik-iterations N] [--bones NAME,NAME]
//        [--no-ik] [--no-grant] [--pmx-animation] [--float32-time] [--bezier-own-rows]
//        [--rotations] [--timing]
//
// stdout: one JSON object
//   { "three": "0.171.0", "model": ..., "motion": ..., "frames": [f...],
//     "bones": [name...], "indices": [model bone index...],
//     "positions": [ [ [x,y,z] per bone ] per frame ],
//     "rotations": [ [ [x,y,z,w] per bone ] per frame ] }   (with --rotations only)
// Everything else (three's own warnings, the quirk notes below) goes to stderr.
//
// How a frame is evaluated
//   Frame f is evaluated at t = f / 30 s, set absolutely: every action is
//   reset (time 0, unpaused) and the mixer clock zeroed, then the helper is
//   stepped once by delta = t, so action.time = 0 + t = t exactly, with no
//   float error accumulated across frames, and frames can come in any order.
//   One helper.update() restores the bones to the previous mixer output
//   (undoing last frame's IK/grant), runs the mixer, then CCDIKSolver.update()
//   over all IK chains in PMX bone order, then GrantSolver.update() over all
//   grants (parents before children). Physics is off. The actions play once and
//   clamp, so frames past the last key hold it instead of wrapping to frame 0.
//
// Coordinates
//   mmd-parser is called with leftToRight = true, as MMDLoader does, so three
//   works with z negated. The output undoes it: MMD position = (x, y, -z).
//
// Quirks of three's runtime (the first four are reported on stderr when the
// input triggers them)
//   - Bézier curves: all four (X, Y, Z, rotation) are read from row 0 of each
//     key's 64-byte interpolation block; the other rows are never looked at.
//     Row-0 bytes 2 and 3 (Z x1, rotation x1) are often 0 or physics flags.
//   - Show/IK keys (the VMD section after self-shadow) are not parsed at all:
//     IK is always on.
//   - Grants: only global rotation inherit is applied; position inherit and
//     local inherit are ignored. All grants are applied after all IK.
//   - Key times are float32 and keys less than 1.5 frames apart are not
//     interpolated (the earlier key is held): at t = f/30 slightly below
//     fround(f/30) a 1-frame-apart key f is missed (see --float32-time).
//   - The Bézier solver (15 bisection steps, |x error| < 1e-5) is run even at
//     a key, so key values come back slightly off (up to 6e-3 units on
//     walk.vmd's IK bones, where row 0 gives an x1 of 0).
//   - CCD skips a link once its angle to the target is below 1e-5 rad, so even
//     a converged chain keeps a residual of ~1e-4 units.
//
// Deviations from stock three, on purpose
//   - Materials are stubbed (see plainMaterialBuilder).
//   - The helper's bone backup is float64 instead of float32 (see below).
//   - A VMD that ends after its morph section gets an empty camera section
//     appended so mmd-parser can read it.
//   - Opt-in only: --ik-iterations, --bezier-own-rows, --float32-time.

import { readFileSync } from 'node:fs';
import { basename, dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

import { LoopOnce, MeshBasicMaterial, Quaternion, Vector3, REVISION } from 'three';
import { MMDParser } from 'three/examples/jsm/libs/mmdparser.module.js';
import { MMDLoader } from 'three/examples/jsm/loaders/MMDLoader.js';
import { MMDAnimationHelper } from 'three/examples/jsm/animation/MMDAnimationHelper.js';

const here = dirname(fileURLToPath(import.meta.url));

function threeVersion() {
	try {
		return JSON.parse(readFileSync(join(here, 'node_modules', 'three', 'package.json'), 'utf8')).version;
	} catch {
		return `r${REVISION}`;
	}
}

function warn(message) {
	process.stderr.write(`play.mjs: ${message}\n`);
}

function usage(message) {
	if (message) warn(message);
	process.stderr.write(
		'usage: node play.mjs MODEL.pmx|MODEL.pmd MOTION.vmd [--frames F,F,A..B | --all]\n' +
		'                     [--ik-iterations N] [--bones NAME,NAME] [--no-ik] [--no-grant]\n' +
		'                     [--pmx-animation] [--float32-time] [--bezier-own-rows] [--rotations] [--timing]\n');
	process.exit(2);
}

// ---- command line ---------------------------------------------------------

function parseFrames(text) {
	const frames = [];
	for (const part of text.split(',')) {
		const item = part.trim();
		if (item === '') continue;
		const range = item.match(/^(\d+)\.\.(\d+)$/);
		if (range) {
			const a = Number(range[1]), b = Number(range[2]);
			if (b < a) usage(`empty frame range ${item}`);
			for (let f = a; f <= b; f++) frames.push(f);
			continue;
		}
		const f = Number(item);
		if (!Number.isFinite(f) || f < 0) usage(`bad frame ${item}`);
		frames.push(f);
	}
	if (frames.length === 0) usage('--frames needs at least one frame');
	return frames;
}

const options = {
	frames: null, // null: --all
	ikIterations: null,
	bones: null,
	ik: true,
	grant: true,
	pmxAnimation: false,
	float32Time: false,
	bezierOwnRows: false,
	timing: false,
	rotations: false,
};
const positional = [];
{
	const argv = process.argv.slice(2);
	const value = (i, name) => {
		if (argv[i].includes('=')) return [argv[i].slice(argv[i].indexOf('=') + 1), i];
		if (i + 1 >= argv.length) usage(`${name} needs a value`);
		return [argv[i + 1], i + 1];
	};
	for (let i = 0; i < argv.length; i++) {
		const a = argv[i];
		const name = a.split('=')[0];
		if (name === '--frames') {
			let v; [v, i] = value(i, name);
			options.frames = parseFrames(v);
		} else if (a === '--all') {
			options.frames = null;
		} else if (name === '--ik-iterations') {
			let v; [v, i] = value(i, name);
			const n = Number(v);
			if (!Number.isInteger(n) || n < 1) usage(`bad --ik-iterations ${v}`);
			options.ikIterations = n;
		} else if (name === '--bones') {
			let v; [v, i] = value(i, name);
			options.bones = v.split(',').map((s) => s.trim()).filter((s) => s !== '');
		} else if (a === '--no-ik') options.ik = false;
		else if (a === '--no-grant') options.grant = false;
		else if (a === '--pmx-animation') options.pmxAnimation = true;
		else if (a === '--float32-time') options.float32Time = true;
		else if (a === '--bezier-own-rows') options.bezierOwnRows = true;
		else if (a === '--timing') options.timing = true;
		else if (a === '--rotations') options.rotations = true;
		else if (a === '-h' || a === '--help') usage();
		else if (a.startsWith('--')) usage(`unknown option ${a}`);
		else positional.push(a);
	}
	if (positional.length !== 2) usage('need exactly MODEL and MOTION');
}
const [modelPath, motionPath] = positional;
const startTime = performance.now();

// ---- loading --------------------------------------------------------------

function readArrayBuffer(path) {
	let bytes;
	try {
		bytes = readFileSync(path);
	} catch (e) {
		warn(`cannot read ${path}: ${e.message}`);
		process.exit(1);
	}
	// a Buffer may be a view into a shared pool: hand the parser its own copy
	return bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
}

function fail(what, e) {
	warn(`${what}: ${e && e.message ? e.message : e}`);
	process.exit(1);
}

// MMDLoader's material builder loads textures (TextureLoader/TGALoader need
// an Image/canvas/document). Bone evaluation never looks at materials, so it
// is replaced by one that hands back one plain material per PMX/PMD material
// (the geometry groups index into that array).
const plainMaterialBuilder = {
	setCrossOrigin() { return this; },
	setResourcePath() { return this; },
	build(data) {
		const materials = [];
		for (let i = 0; i < data.metadata.materialCount; i++) {
			materials.push(new MeshBasicMaterial({ name: data.materials[i].name || `material${i}` }));
		}
		return materials;
	},
};

const parser = new MMDParser.Parser();

const modelBuffer = readArrayBuffer(modelPath);
// MMDLoader picks the parser from the first three bytes, not the file name
const magic = new TextDecoder('utf-8').decode(new Uint8Array(modelBuffer, 0, Math.min(3, modelBuffer.byteLength))).toLowerCase();
if (magic !== 'pmx' && magic !== 'pmd') fail(modelPath, new Error(`not a PMX/PMD file (starts with "${magic}")`));

let modelData;
try {
	modelData = magic === 'pmd' ? parser.parsePmd(modelBuffer, true) : parser.parsePmx(modelBuffer, true);
} catch (e) {
	fail(`mmd-parser rejects ${modelPath}`, e);
}

// Byte offset where the morph section of a VMD ends (or -1 if the file is
// shorter than its own counts say).
function vmdMorphSectionEnd(buffer) {
	const dv = new DataView(buffer);
	let p = 50; // 30-byte magic + 20-byte model name
	for (const recordSize of [111, 23]) {
		if (p + 4 > buffer.byteLength) return -1;
		p += 4 + dv.getUint32(p, true) * recordSize;
		if (p > buffer.byteLength) return -1;
	}
	return p;
}

let vmdBuffer = readArrayBuffer(motionPath);
let vmd;
try {
	vmd = parser.parseVmd(vmdBuffer, true);
} catch (e) {
	// mmd-parser always reads a camera count; a VMD that ends right after its
	// morph section (valid, written by several tools) makes it throw. Hand it
	// the same file with an explicit empty camera section instead.
	if (vmdMorphSectionEnd(vmdBuffer) !== vmdBuffer.byteLength) fail(`mmd-parser rejects ${motionPath}`, e);
	const padded = new Uint8Array(vmdBuffer.byteLength + 4);
	padded.set(new Uint8Array(vmdBuffer));
	vmdBuffer = padded.buffer;
	try {
		vmd = parser.parseVmd(vmdBuffer, true);
	} catch (e2) {
		fail(`mmd-parser rejects ${motionPath}`, e2);
	}
	warn('VMD ends after the morph section; an empty camera section was appended for mmd-parser');
}

// ---- notes on what three will not reproduce -------------------------------

function noteQuirks() {
	// duplicate bone names: three binds a VMD track (and getBoneByName) to the
	// first bone of that name only
	const modelBones = modelData.bones;
	const seen = new Map();
	for (let i = 0; i < modelBones.length; i++) {
		const list = seen.get(modelBones[i].name) || [];
		list.push(i);
		seen.set(modelBones[i].name, list);
	}
	const dups = [...seen].filter(([, list]) => list.length > 1);
	if (dups.length > 0) {
		warn(`model has ${dups.length} duplicated bone name(s); three animates only the first of each: ` +
			dups.map(([n, list]) => `${n} [${list.join(',')}]`).join(', '));
	}

	// VMD bones the model lacks (skipped by three, as by MMD)
	const missing = new Set();
	for (const m of vmd.motions) if (!seen.has(m.boneName)) missing.add(m.boneName);
	if (missing.size > 0) warn(`${missing.size} VMD bone name(s) not in the model are ignored`);

	// Bézier rows: three reads curve c (0 X, 1 Y, 2 Z, 3 rotation) from row 0,
	// bytes c, c+4, c+8, c+12 (x1, y1, x2, y2). The usual layout repeats it in
	// row c at bytes 16c + 0, 4, 8, 12, and row-0 bytes 2 and 3 (Z x1 and
	// rotation x1) are the ones files overwrite (0, or physics-toggle flags).
	const curveNames = ['X', 'Y', 'Z', 'R'], partNames = ['x1', 'y1', 'x2', 'y2'];
	const diffCounts = new Map();
	let rowMismatch = 0;
	const rowBones = new Set();
	for (const m of vmd.motions) {
		if (!seen.has(m.boneName)) continue;
		const ip = m.interpolation;
		let differs = false;
		for (let c = 1; c < 4; c++) {
			for (let k = 0; k < 4; k++) {
				if (ip[c + 4 * k] === ip[16 * c + 4 * k]) continue;
				differs = true;
				const key = `${curveNames[c]} ${partNames[k]}`;
				diffCounts.set(key, (diffCounts.get(key) || 0) + 1);
			}
		}
		if (differs) { rowMismatch++; rowBones.add(m.boneName); }
	}
	if (rowMismatch > 0) {
		const detail = [...diffCounts].map(([k, n]) => `${k} ×${n}`).join(', ');
		warn(`${rowMismatch} bone key(s) on ${rowBones.size} bone(s) have a curve whose own row disagrees with ` +
			`row 0 (${detail}); three takes all four curves from row 0 (--bezier-own-rows reads each from its own row)`);
	}

	// keys one frame apart: three does not interpolate between keys less than
	// 1.5 frames apart (it holds the earlier one), and its key times are
	// float32, so at t = f/30 just below fround(f/30) it is still in the
	// previous interval and returns the previous key: frame f shows frame f-1
	if (!options.float32Time) {
		const framesByBone = new Map();
		for (const m of vmd.motions) {
			if (!seen.has(m.boneName)) continue;
			const list = framesByBone.get(m.boneName) || [];
			list.push(m.frameNum);
			framesByBone.set(m.boneName, list);
		}
		let pairs = 0, hit = 0;
		for (const list of framesByBone.values()) {
			const sorted = [...new Set(list)].sort((a, b) => a - b);
			for (let i = 1; i < sorted.length; i++) {
				if (sorted[i] - sorted[i - 1] !== 1) continue;
				pairs++;
				if (Math.fround(sorted[i] / 30) > sorted[i] / 30) hit++;
			}
		}
		if (pairs > 0) {
			warn(`${pairs} bone key pair(s) are 1 frame apart; at t = f/30 three returns the earlier key at ${hit} ` +
				'of them (float32 key times): use --float32-time to evaluate at fround(f/30)');
		}
	}

	// show/IK keys: mmd-parser stops after the camera section
	const ikKeys = countShowIkKeys(new Uint8Array(vmdBuffer));
	if (ikKeys.keys > 0) {
		warn(`${ikKeys.keys} show/IK key(s) (${ikKeys.ikOff} turning an IK off) are ignored by three: IK stays on`);
	}

	// grants three does not apply (its GrantSolver does global rotation only)
	const skipped = modelBones.filter((b) => b.grant !== undefined && (b.grant.isLocal || b.grant.affectPosition));
	if (skipped.length > 0 && options.grant) {
		const label = (b) => `${b.name}${b.grant.isLocal ? '(local)' : ''}${b.grant.affectPosition ? '(position)' : ''}`;
		warn(`${skipped.length} grant(s) with local and/or position inherit are ignored ` +
			`(local inherit: nothing applied; position inherit: the position part is dropped): ${skipped.map(label).join(', ')}`);
	}
	if (modelData.metadata.format === 'pmd') {
		warn('PMD model: no grants; three limits IK links named *ひざ* to x-axis rotation and uses 4 × the PMD angle limit');
	}
}

noteQuirks();

if (options.bezierOwnRows) {
	// Not three's behaviour: copy curve c (Y, Z, rotation) from its own row c
	// into the row-0 bytes three reads, so a difference caused only by the
	// row-0 quirk can be told from a real one.
	for (const m of vmd.motions) {
		const ip = m.interpolation;
		for (let c = 1; c < 4; c++) for (let k = 0; k < 4; k++) ip[c + 4 * k] = ip[16 * c + 4 * k];
	}
	warn('--bezier-own-rows: each curve is read from its own row, not three\'s row 0');
}

const loader = new MMDLoader();
loader.meshBuilder.materialBuilder = plainMaterialBuilder;

let mesh, clip;
try {
	mesh = loader.meshBuilder.build(modelData, '', undefined, undefined);
} catch (e) {
	fail(`MMDLoader cannot build a mesh from ${modelPath}`, e);
}
try {
	clip = loader.animationBuilder.build(vmd, mesh);
} catch (e) {
	fail(`MMDLoader cannot build an animation from ${motionPath}`, e);
}

const mmd = mesh.geometry.userData.MMD;
const bones = mesh.skeleton.bones;

if (options.ikIterations !== null) {
	// the helper's CCDIKSolver holds this same array (and PMX bones[i].ik the
	// same objects), so this reaches every chain
	for (const ik of mmd.iks) ik.iteration = options.ikIterations;
}

// Counts the records of the show/IK section, which sits after the camera,
// light and self-shadow sections. A file that ends earlier simply has none.
function countShowIkKeys(bytes) {
	const dv = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
	let p = 50; // 30-byte magic + 20-byte model name
	const section = (recordSize) => {
		if (p + 4 > bytes.length) return false;
		const n = dv.getUint32(p, true);
		p += 4 + n * recordSize;
		return p <= bytes.length;
	};
	const result = { keys: 0, ikOff: 0 };
	if (!section(111) || !section(23) || !section(61) || !section(28) || !section(9)) return result;
	if (p + 4 > bytes.length) return result;
	const n = dv.getUint32(p, true);
	p += 4;
	for (let i = 0; i < n; i++) {
		if (p + 9 > bytes.length) break;
		const count = dv.getUint32(p + 5, true);
		p += 9;
		let off = false;
		for (let j = 0; j < count && p + 21 <= bytes.length; j++, p += 21) if (bytes[p + 20] === 0) off = true;
		result.keys++;
		if (off) result.ikOff++;
	}
	return result;
}

// ---- playing --------------------------------------------------------------

const helper = new MMDAnimationHelper({ pmxAnimation: options.pmxAnimation });
helper.add(mesh, { animation: clip, physics: false });
helper.enable('ik', options.ik);
helper.enable('grant', options.grant);

// the helper keeps its per-mesh state in a WeakMap (not a public field)
const meshState = helper.objects.get(mesh);
const mixer = meshState.mixer;

// Before each mixer run the helper restores the bones from a backup of the
// previous mixer output (undoing IK/grant), and the mixer only writes a bone
// whose value changed since its last write. The helper allocates that backup
// as a Float32Array, so a bone whose track value did not change keeps a
// float32-rounded copy, and untracked bones drop to float32 after the first
// frame: results then move by up to ~5e-7 units with the order the frames are
// evaluated in. Giving it a float64 backup holding the bind pose, which
// _saveBones/_restoreBones use as they find it, makes every frame exactly
// reproducible in any order. (Stock three differs from this by float32
// rounding only.)
{
	const backup = new Float64Array(bones.length * 7);
	bones.forEach((bone, i) => {
		bone.position.toArray(backup, i * 7);
		bone.quaternion.toArray(backup, i * 7 + 3);
	});
	meshState.backupBones = backup;
}
const action = mixer.clipAction(clip);
action.setLoop(LoopOnce, 1);
action.clampWhenFinished = true;

function motionLastFrame() {
	let last = 0;
	for (const m of vmd.motions) last = Math.max(last, m.frameNum);
	for (const m of vmd.morphs) last = Math.max(last, m.frameNum);
	return last;
}

const frames = options.frames !== null
	? options.frames
	: Array.from({ length: motionLastFrame() + 1 }, (_, f) => f);

// selected bones, in model order
let selected;
if (options.bones === null) {
	selected = bones.map((_, i) => i);
} else {
	const wanted = new Set(options.bones);
	for (const name of wanted) {
		if (!bones.some((b) => b.name === name)) usage(`no bone named ${name} in ${modelPath}`);
	}
	selected = [];
	for (let i = 0; i < bones.length; i++) if (wanted.has(bones[i].name)) selected.push(i);
}

function evaluate(frame) {
	const t = options.float32Time ? Math.fround(frame / 30) : frame / 30;
	// set the time absolutely: zero the clocks, then step once by t
	mixer.time = 0;
	for (const a of mixer._actions) a.reset();
	helper.update(t);
	const expected = Math.min(t, clip.duration);
	if (action.time !== expected) warn(`frame ${frame}: action time ${action.time} != ${expected}`);
	// the grant solver leaves world matrices stale: refresh them once
	mesh.updateMatrixWorld(true);
}

const loadedTime = performance.now();
const world = new Vector3();
const turn = new Quaternion();
const unitScale = new Vector3();
const positions = [];
const rotations = [];
for (const frame of frames) {
	evaluate(frame);
	const row = [];
	const turns = [];
	for (const i of selected) {
		// same as bones[i].getWorldPosition() now that the matrices are fresh
		world.setFromMatrixPosition(bones[i].matrixWorld);
		row.push([world.x, world.y, -world.z]);
		if (options.rotations) {
			// The bone's world rotation (its rest orientation is the identity, as in MMD), in
			// MMD coordinates: mirroring z maps the quaternion (x, y, z, w) to (-x, -y, z, w).
			bones[i].matrixWorld.decompose(world, turn, unitScale);
			turns.push([-turn.x, -turn.y, turn.z, turn.w]);
		}
	}
	positions.push(row);
	if (options.rotations) rotations.push(turns);
}

const playedTime = performance.now();

// ---- output ---------------------------------------------------------------

const header = {
	three: threeVersion(),
	model: basename(modelPath),
	model_name: modelData.metadata.modelName,
	motion: basename(motionPath),
	format: mmd.format,
	ik_iterations: options.ikIterations,
	ik: options.ik,
	grant: options.grant,
	pmx_animation: options.pmxAnimation,
	time: options.float32Time ? 'fround(f/30)' : 'f/30',
	clip_duration_frames: clip.duration * 30,
	frames,
	bones: selected.map((i) => bones[i].name),
	indices: selected,
};

// one frame per line: --all on a long motion is tens of MB of JSON
const out = [];
out.push(JSON.stringify(header).slice(0, -1));
out.push(',"positions":[');
for (let k = 0; k < positions.length; k++) {
	out.push((k > 0 ? ',\n' : '\n') + JSON.stringify(positions[k]));
}
out.push('\n]');
if (options.rotations) {
	out.push(',"rotations":[');
	for (let k = 0; k < rotations.length; k++) {
		out.push((k > 0 ? ',\n' : '\n') + JSON.stringify(rotations[k]));
	}
	out.push('\n]');
}
out.push('}\n');
process.stdout.write(out.join(''));

if (options.timing) {
	const ms = (a, b) => (b - a).toFixed(1);
	warn(`timing: load+build ${ms(startTime, loadedTime)} ms, ${frames.length} frame(s) ${ms(loadedTime, playedTime)} ms ` +
		`(${((playedTime - loadedTime) / Math.max(1, frames.length)).toFixed(3)} ms/frame), ` +
		`JSON ${ms(playedTime, performance.now())} ms`);
}
