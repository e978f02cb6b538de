// The three.js addon in a real browser (Debian's chromium, WebGL2 on SwiftShader): exported
// GLBs of the teapot and the bunny rendered at 512 × 512, read back from the canvas and compared
// with the CPU renderer for the same camera and environment (masked PSNR, `mirrorbake compare`):
// envmap, table-vertex and table-pixel against the CPU's same mode, hybrid against the CPU's
// raytrace. hybrid with the GLB's direction masks (`export --masks`) is the web's own raytrace,
// pixel for pixel, and traces what the CPU's conservative flag traces. And a damaged GLB: one
// warning, an envmap image, no exception.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { mirrorbake, REPO_ROOT, SHARED, WEB_ROOT } from './helpers/cli.mjs';
import { chromiumPath, openHarness } from './helpers/browser.mjs';
import { encodePng } from './helpers/png.mjs';
import { parseGlb, writeGlb } from './helpers/glb.mjs';
import { crc32 } from '../src/MirrorBakeTable.js';
import { fresnelConductor, resolveMetal } from '../src/MirrorBakeMetals.js';

const OUT = path.join( WEB_ROOT, 'test/out/browser' );
const ENV = path.join( REPO_ROOT, 'crates/mirrorbake-assets/data/env' );
const SIZE = 512;
/** The bar the issue sets: far above the table's own error, far below a wrong convention. */
const MIN_PSNR_DB = 35;
const WEB_MODES = [ 'envmap', 'table-vertex', 'table-pixel', 'hybrid' ];
const CPU_MODE = { 'envmap': 'envmap', 'table-vertex': 'table-vertex', 'table-pixel': 'table-pixel', 'hybrid': 'raytrace' };

const scenes = [ { name: 'teapot', mesh: 'teapot', env: 'city', camera: { origin: [ 2.6, 1.6, 4.2 ], target: [ 0, 0, 0 ], up: [ 0, 1, 0 ], fov: 35 } } ];
const bunny = path.join( SHARED, 'assets/mesh/bunny.obj' );
if ( fs.existsSync( bunny ) ) {

	const ref = JSON.parse( fs.readFileSync( path.join( SHARED, 'reference/scenes.json' ), 'utf8' ) ).scenes.find( ( s ) => s.name === 'bunny_city_k8' );
	scenes.push( { name: 'bunny', mesh: bunny, env: 'city', camera: { origin: ref.camera.origin, target: ref.camera.target, up: ref.camera.up, fov: ref.camera.vfov } } );

} else {

	console.log( `# skipping the bunny: ${bunny} is absent` );

}

const skip = chromiumPath() ? false : 'no chromium (apt-get install chromium)';
let harness;
before( async () => {

	if ( skip ) return;
	fs.mkdirSync( OUT, { recursive: true } );
	harness = await openHarness( { out: OUT, env: ENV } );

} );
after( async () => harness?.close() );

const cameraArgs = ( c ) => [ '--origin', c.origin.join( ',' ), '--target', c.target.join( ',' ), '--up', c.up.join( ',' ), '--fov', c.fov ];

function savePixels( file, base64 ) {

	fs.writeFileSync( file, encodePng( SIZE, SIZE, Buffer.from( base64, 'base64' ) ) );

}

for ( const scene of scenes ) {

	test( `${scene.name}: every mode matches the CPU renderer`, { skip, timeout: 600_000 }, async () => {

		const glb = path.join( OUT, `${scene.name}.glb` );
		mirrorbake( 'export', scene.mesh, '-o', glb );
		const mask = path.join( OUT, `${scene.name}_mask.png` );
		for ( const mode of new Set( Object.values( CPU_MODE ) ) ) {

			mirrorbake( 'render', glb, '--table', glb, '--mode', mode, '--env', scene.env, ...cameraArgs( scene.camera ), '--size', `${SIZE}x${SIZE}`, '--spp', 1, '-o', path.join( OUT, `${scene.name}_cpu_${mode}.png` ), '--mask', mask );

		}

		const result = await harness.render( { glb: `/out/${scene.name}.glb`, env: `/env/${scene.env}.exr`, modes: WEB_MODES, camera: scene.camera, width: SIZE, height: SIZE } );
		assert.deepEqual( result.warnings, [] );
		assert.deepEqual( harness.errors, [] );
		assert.equal( result.materials, 1 );
		const summary = {};
		for ( const r of result.results ) {

			assert.equal( r.effectiveMode, r.mode );
			const web = path.join( OUT, `${scene.name}_web_${r.mode}.png` );
			savePixels( web, r.pixels );
			const cpu = path.join( OUT, `${scene.name}_cpu_${CPU_MODE[ r.mode ]}.png` );
			const metrics = JSON.parse( mirrorbake( 'compare', web, cpu, '--mask', mask, '--heatmap', path.join( OUT, `${scene.name}_flip_${r.mode}.png` ) ) );
			summary[ r.mode ] = { psnr_masked_db: +metrics.psnr_masked_db.toFixed( 2 ), flip_masked: metrics.flip_masked, against: `cpu ${CPU_MODE[ r.mode ]}`, traced_share: r.traced ? +r.traced.share.toFixed( 4 ) : undefined };

		}

		console.log( `# ${scene.name}: ${JSON.stringify( summary )}` );
		fs.writeFileSync( path.join( OUT, `${scene.name}_psnr.json` ), JSON.stringify( summary, null, 1 ) );
		for ( const [ mode, m ] of Object.entries( summary ) ) assert.ok( m.psnr_masked_db >= MIN_PSNR_DB, `${scene.name} ${mode}: ${m.psnr_masked_db} dB against the CPU's ${CPU_MODE[ mode ]} (need ${MIN_PSNR_DB})` );

	} );

}

for ( const scene of scenes ) {

	test( `${scene.name}: the table modes draw the same image with and without their lookup shortcuts`, { skip, timeout: 600_000 }, async () => {

		// A shortcut taken where a corner's cell has a k ≠ 1 corner would draw the environment
		// where the full lookup draws a self-reflection (18 % of the teapot's object pixels)
		const name = `${scene.name}_shortcuts`;
		mirrorbake( 'export', scene.mesh, '-o', path.join( OUT, `${name}.glb` ) );
		const modes = [ 'table-pixel', 'table-vertex' ].flatMap( ( mode ) => [ { mode }, { mode, lookupShortcuts: false } ] );
		const result = await harness.render( { glb: `/out/${name}.glb`, env: `/env/${scene.env}.exr`, modes, camera: scene.camera, width: SIZE, height: SIZE } );
		assert.deepEqual( result.warnings, [] );
		assert.deepEqual( harness.errors, [] );
		const px = ( r ) => Buffer.from( r.pixels, 'base64' );
		for ( let i = 0; i < modes.length; i += 2 ) {

			// Up to one level of float noise: the shortcut's k = 1 weight is 1, the lookup's the
			// sum of the corners' bilinear weights
			assert.equal( differingPixels( px( result.results[ i ] ), px( result.results[ i + 1 ] ), 1 ), 0, `${modes[ i ].mode}` );

		}

	} );

}

/** Pixels (RGBA, 8 bits) whose colour differs by more than `tolerance` in a channel. */
function differingPixels( a, b, tolerance = 0 ) {

	let n = 0;
	for ( let i = 0; i < a.length; i += 4 ) if ( Math.max( Math.abs( a[ i ] - b[ i ] ), Math.abs( a[ i + 1 ] - b[ i + 1 ] ), Math.abs( a[ i + 2 ] - b[ i + 2 ] ) ) > tolerance ) n ++;
	return n;

}

/** The GLB at `file` with every triangle side's direction mask set to pool entry `entry` (0 empty, 1 full), resealed. */
function withEveryMask( file, entry ) {

	const glb = parseGlb( fs.readFileSync( file ) );
	const m = glb.json.meshes[ 0 ].primitives[ 0 ].extensions.MIRRORBAKE_self_reflection.directionMasks;
	const bin = Buffer.from( glb.bin );
	const at = ( view ) => glb.json.bufferViews[ view ].byteOffset ?? 0;
	const index = new Uint32Array( bin.buffer, bin.byteOffset + at( m.index ), glb.json.bufferViews[ m.index ].byteLength / 4 );
	index.fill( entry );
	m.crc32 = crc32( [ index, new Uint8Array( bin.buffer, bin.byteOffset + at( m.words ), glb.json.bufferViews[ m.words ].byteLength ) ] );
	return writeGlb( glb.json, bin );

}

for ( const scene of scenes ) {

	test( `${scene.name}: hybrid with direction masks is the web's raytrace and traces what the CPU's conservative flag does`, { skip, timeout: 600_000 }, async () => {

		const name = `${scene.name}_masks`;
		const glb = path.join( OUT, `${name}.glb` );
		assert.match( mirrorbake( 'export', scene.mesh, '--masks', '-o', glb ), /direction masks/ );
		const mask = path.join( OUT, `${name}_mask.png` );
		const view = [ '--env', scene.env, ...cameraArgs( scene.camera ), '--size', `${SIZE}x${SIZE}`, '--spp', 1 ];
		const cpuRaytrace = path.join( OUT, `${name}_cpu_raytrace.png` );
		mirrorbake( 'render', glb, '--table', glb, '--mode', 'raytrace', ...view, '-o', cpuRaytrace, '--mask', mask );
		const cpu = {};
		for ( const flag of [ 'conservative', 'table' ] ) cpu[ flag ] = JSON.parse( mirrorbake( 'render', glb, '--table', glb, '--mode', 'hybrid', '--hybrid-flag', flag, ...view, '--json', '-o', path.join( OUT, `${name}_cpu_hybrid_${flag}.png` ) ) );

		const result = await harness.render( { glb: `/out/${name}.glb`, env: `/env/${scene.env}.exr`, modes: [ 'hybrid', { mode: 'hybrid', hybridFlag: 'table' }, 'raytrace' ], camera: scene.camera, width: SIZE, height: SIZE } );
		assert.deepEqual( result.warnings, [] );
		assert.deepEqual( harness.errors, [] );
		const [ masks, table, raytrace ] = result.results;
		assert.equal( masks.hybridFlag, 'conservative' );
		assert.equal( table.hybridFlag, 'table' );
		const psnr = {};
		for ( const [ flag, r ] of [ [ 'conservative', masks ], [ 'table', table ], [ 'raytrace', raytrace ] ] ) {

			const web = path.join( OUT, `${name}_web_${flag}.png` );
			savePixels( web, r.pixels );
			psnr[ flag ] = JSON.parse( mirrorbake( 'compare', web, cpuRaytrace, '--mask', mask ) ).psnr_masked_db;

		}

		const px = ( r ) => Buffer.from( r.pixels, 'base64' );
		const summary = {
			psnr_vs_cpu_raytrace_db: Object.fromEntries( Object.entries( psnr ).map( ( [ k, v ] ) => [ k, +v.toFixed( 2 ) ] ) ),
			traced_web: { conservative: masks.traced.tracedPixels, table: table.traced.tracedPixels, of: masks.traced.objectPixels },
			traced_cpu: { conservative: cpu.conservative.traced_samples, table: cpu.table.traced_samples, of: cpu.conservative.object_samples },
			differ_from_web_raytrace: { conservative: differingPixels( px( masks ), px( raytrace ), 1 ), table: differingPixels( px( table ), px( raytrace ), 1 ) },
		};
		console.log( `# ${name}: ${JSON.stringify( summary )}` );
		fs.writeFileSync( path.join( OUT, `${name}.json` ), JSON.stringify( summary, null, 1 ) );

		// The conservative hybrid is raytrace: every pixel, up to float noise
		assert.equal( summary.differ_from_web_raytrace.conservative, 0 );
		assert.ok( psnr.conservative >= MIN_PSNR_DB && psnr.conservative >= psnr.table, JSON.stringify( psnr ) );
		// And the masks decide: another share than the table flag's, neither none nor all
		assert.notEqual( masks.traced.tracedPixels, table.traced.tracedPixels );
		assert.ok( masks.traced.share > 0.01 && masks.traced.share < 0.5, `traced share ${masks.traced.share}` );
		// The same decisions as the CPU's (mirrorbake_core::visibility): the web rasterises a few
		// silhouette pixels more or less than the CPU's rays hit, nothing else may differ
		const slack = Math.abs( masks.traced.objectPixels - cpu.conservative.object_samples ) + 0.002 * cpu.conservative.object_samples;
		for ( const [ flag, r ] of [ [ 'conservative', masks ], [ 'table', table ] ] ) {

			assert.ok( Math.abs( r.traced.tracedPixels - cpu[ flag ].traced_samples ) <= slack, `${flag}: the web traces ${r.traced.tracedPixels}, the CPU ${cpu[ flag ].traced_samples} (slack ${slack})` );

		}

		if ( scene !== scenes[ 0 ] ) return;
		// Masks that are wrong show: all empty (only grazing directions traced) loses
		// self-reflections that raytrace has; all full traces everything
		const small = { env: `/env/${scene.env}.exr`, camera: scene.camera, width: SIZE / 2, height: SIZE / 2 };
		fs.writeFileSync( path.join( OUT, `${name}_empty.glb` ), withEveryMask( glb, 0 ) );
		fs.writeFileSync( path.join( OUT, `${name}_full.glb` ), withEveryMask( glb, 1 ) );
		const empty = await harness.render( { ...small, glb: `/out/${name}_empty.glb`, modes: [ 'hybrid', 'raytrace' ] } );
		const full = await harness.render( { ...small, glb: `/out/${name}_full.glb`, modes: [ 'hybrid' ] } );
		assert.deepEqual( [ ...empty.warnings, ...full.warnings ], [] );
		assert.ok( empty.results[ 0 ].traced.share < 0.01, `empty masks: traced share ${empty.results[ 0 ].traced.share}` );
		const missed = differingPixels( px( empty.results[ 0 ] ), px( empty.results[ 1 ] ), 1 );
		assert.ok( missed > 100, `empty masks: only ${missed} pixels differ from raytrace` );
		assert.equal( full.results[ 0 ].traced.share, 1 );

	} );

}

test( 'a damaged GLB warns once and renders as envmap, never blank', { skip, timeout: 300_000 }, async () => {

	const good = path.join( OUT, 'sphere.glb' );
	mirrorbake( 'export', 'sphere', '-o', good );
	const bytes = fs.readFileSync( good );
	// The extension's data: cut the binary chunk short, so the entries run past the file
	const jsonLength = bytes.readUInt32LE( 12 );
	const json = JSON.parse( bytes.subarray( 20, 20 + jsonLength ).toString() );
	const variants = {
		truncated: () => {

			const ext = json.meshes[ 0 ].primitives[ 0 ].extensions.MIRRORBAKE_self_reflection;
			const copy = structuredClone( json );
			copy.bufferViews[ ext.mask ].byteLength -= 8;
			return copy;

		},
		version: () => {

			const copy = structuredClone( json );
			copy.meshes[ 0 ].primitives[ 0 ].extensions.MIRRORBAKE_self_reflection.version = 99;
			return copy;

		},
		mismatch: () => {

			const copy = structuredClone( json );
			copy.meshes[ 0 ].primitives[ 0 ].extensions.MIRRORBAKE_self_reflection.meshCrc32 ^= 1;
			return copy;

		},
	};
	const camera = { origin: [ 0, 0.5, 3.5 ], target: [ 0, 0, 0 ], up: [ 0, 1, 0 ], fov: 35 };
	const reference = await harness.render( { glb: '/out/sphere.glb', env: '/env/city.exr', modes: [ 'envmap' ], camera, width: 64, height: 64 } );
	for ( const [ name, make ] of Object.entries( variants ) ) {

		let text = JSON.stringify( make() );
		while ( text.length % 4 ) text += ' ';
		const bin = bytes.subarray( 20 + jsonLength );
		const out = Buffer.concat( [ bytes.subarray( 0, 12 ), Buffer.alloc( 8 ), Buffer.from( text ), bin ] );
		out.writeUInt32LE( text.length, 12 );
		out.write( 'JSON', 16, 'ascii' );
		out.writeUInt32LE( out.length, 8 );
		fs.writeFileSync( path.join( OUT, `sphere_${name}.glb` ), out );
		const r = await harness.render( { glb: `/out/sphere_${name}.glb`, env: '/env/city.exr', modes: [ 'table-pixel', 'hybrid' ], camera, width: 64, height: 64 } );
		assert.equal( r.warnings.length, 1, `${name}: ${JSON.stringify( r.warnings )}` );
		assert.match( r.warnings[ 0 ], /MIRRORBAKE_self_reflection: .*rendering envmap/ );
		for ( const v of r.results ) {

			assert.equal( v.effectiveMode, 'envmap', name );
			assert.equal( v.pixels, reference.results[ 0 ].pixels, `${name} ${v.mode}: not the envmap image` );

		}

	}

	assert.deepEqual( harness.errors, [] );
	// And the envmap image is not blank: the sphere reflects the city
	const px = Buffer.from( reference.results[ 0 ].pixels, 'base64' );
	assert.ok( new Set( px ).size > 20 );

} );

test( 'exposure and environment rotation match the CPU\'s --exposure and --env-rotate', { skip, timeout: 300_000 }, async () => {

	const scene = scenes[ 0 ];
	const glb = path.join( OUT, `${scene.name}.glb` );
	if ( ! fs.existsSync( glb ) ) mirrorbake( 'export', scene.mesh, '-o', glb );
	const mask = path.join( OUT, 'rotated_mask.png' );
	const view = [ '--env', scene.env, ...cameraArgs( scene.camera ), '--size', `${SIZE}x${SIZE}`, '--spp', 1, '--exposure', 1, '--env-rotate', 90 ];
	for ( const mode of [ 'envmap', 'table-pixel' ] ) mirrorbake( 'render', glb, '--table', glb, '--mode', mode, ...view, '-o', path.join( OUT, `rotated_cpu_${mode}.png` ), '--mask', mask );
	const result = await harness.render( { glb: `/out/${scene.name}.glb`, env: `/env/${scene.env}.exr`, modes: [ 'envmap', 'table-pixel' ], camera: scene.camera, width: SIZE, height: SIZE, exposure: 1, envRotation: 90 } );
	for ( const r of result.results ) {

		const web = path.join( OUT, `rotated_web_${r.mode}.png` );
		savePixels( web, r.pixels );
		const metrics = JSON.parse( mirrorbake( 'compare', web, path.join( OUT, `rotated_cpu_${r.mode}.png` ), '--mask', mask ) );
		assert.ok( metrics.psnr_masked_db >= MIN_PSNR_DB, `${r.mode}, exposure 1, rotation 90°: ${metrics.psnr_masked_db.toFixed( 2 )} dB` );

	}

} );

test( 'a metal renders as the CPU\'s --metal in every mode, and changes live', { skip, timeout: 300_000 }, async () => {

	const scene = scenes[ 0 ];
	const glb = path.join( OUT, `${scene.name}.glb` );
	if ( ! fs.existsSync( glb ) ) mirrorbake( 'export', scene.mesh, '-o', glb );
	const size = SIZE;
	const mask = path.join( OUT, 'gold_mask.png' );
	const view = [ '--env', scene.env, ...cameraArgs( scene.camera ), '--size', `${size}x${size}`, '--spp', 1, '--metal', 'gold' ];
	for ( const mode of WEB_MODES ) mirrorbake( 'render', glb, '--table', glb, '--mode', CPU_MODE[ mode ], ...view, '-o', path.join( OUT, `gold_cpu_${mode}.png` ), '--mask', mask );
	const base = { glb: `/out/${scene.name}.glb`, env: `/env/${scene.env}.exr`, modes: WEB_MODES, camera: scene.camera, width: size, height: size };
	const gold = await harness.render( { ...base, metal: 'gold' } );
	const mirror = await harness.render( { ...base, metal: null } );
	for ( const [ i, r ] of gold.results.entries() ) {

		const web = path.join( OUT, `gold_web_${r.mode}.png` );
		savePixels( web, r.pixels );
		const metrics = JSON.parse( mirrorbake( 'compare', web, path.join( OUT, `gold_cpu_${r.mode}.png` ), '--mask', mask ) );
		assert.ok( metrics.psnr_masked_db >= MIN_PSNR_DB, `gold ${r.mode}: ${metrics.psnr_masked_db.toFixed( 2 )} dB against the CPU's ${CPU_MODE[ r.mode ]}` );
		// The same material object, switched back to the mirror: a different, colourless image
		assert.notDeepEqual( r.pixels, mirror.results[ i ].pixels, r.mode );

	}

} );

test( 'metals: presets, eta and k are checked', () => {

	assert.deepEqual( resolveMetal( 'gold' ), { eta: [ 0.183, 0.421, 1.373 ], k: [ 3.424, 2.346, 1.770 ] } );
	assert.equal( resolveMetal( 'mirror' ), null );
	assert.deepEqual( resolveMetal( 'Aluminum' ), resolveMetal( 'aluminium' ) );
	assert.throws( () => resolveMetal( 'brass' ), /unknown metal 'brass': the presets are mirror, gold, copper/ );
	assert.throws( () => resolveMetal( { eta: [ 1, - 1, 1 ], k: [ 1, 1, 1 ] } ), /green channel/ );
	assert.throws( () => resolveMetal( { eta: [ 1, 1 ], k: [ 1, 1, 1 ] } ), /three numbers/ );
	assert.throws( () => resolveMetal( { eta: [ 1, 0, 1 ], k: [ 1, 0, 1 ] } ), /both 0/ );
	// Normal incidence: ((n − 1)² + k²) / ((n + 1)² + k²); vacuum reflects nothing; grazing 1
	const [ n, k ] = [ 0.183, 3.424 ];
	assert.ok( Math.abs( fresnelConductor( 1, n, k ) - ( ( n - 1 ) ** 2 + k * k ) / ( ( n + 1 ) ** 2 + k * k ) ) < 1e-12 );
	assert.ok( Math.abs( fresnelConductor( 0.6, 1, 0 ) ) < 1e-12 );
	assert.equal( fresnelConductor( 0, n, k ), 1 );

} );

test( 'moving the object and the camera together changes nothing', { skip, timeout: 300_000 }, async () => {

	// The table is looked up in the object's own space: translating both, or turning both and the
	// environment about +Y, must give the same image (up to float rounding)
	// So are the direction masks: hybrid with both flags
	const scene = scenes[ 0 ];
	const size = 128;
	if ( ! fs.existsSync( path.join( OUT, `${scene.name}_masks.glb` ) ) ) mirrorbake( 'export', scene.mesh, '--masks', '-o', path.join( OUT, `${scene.name}_masks.glb` ) );
	const base = { glb: `/out/${scene.name}_masks.glb`, env: `/env/${scene.env}.exr`, modes: [ 'table-pixel', 'hybrid', { mode: 'hybrid', hybridFlag: 'table' } ], width: size, height: size };
	const reference = await harness.render( { ...base, camera: scene.camera } );
	const shift = [ 1.5, - 0.5, 2 ];
	const moved = await harness.render( { ...base, camera: { ...scene.camera, origin: scene.camera.origin.map( ( x, i ) => x + shift[ i ] ), target: scene.camera.target.map( ( x, i ) => x + shift[ i ] ) }, objectPosition: shift } );
	const a = 40 * Math.PI / 180;
	const turn = ( [ x, y, z ] ) => [ Math.cos( a ) * x + Math.sin( a ) * z, y, - Math.sin( a ) * x + Math.cos( a ) * z ];
	const turned = await harness.render( { ...base, camera: { ...scene.camera, origin: turn( scene.camera.origin ), target: turn( scene.camera.target ) }, objectRotationY: 40, envRotation: 40 } );
	for ( const [ name, other ] of [ [ 'translated', moved ], [ 'rotated', turned ] ] ) {

		for ( let i = 0; i < reference.results.length; i ++ ) {

			const x = Buffer.from( reference.results[ i ].pixels, 'base64' ), y = Buffer.from( other.results[ i ].pixels, 'base64' );
			let differ = 0;
			for ( let p = 0; p < x.length; p += 4 ) if ( Math.abs( x[ p ] - y[ p ] ) + Math.abs( x[ p + 1 ] - y[ p + 1 ] ) + Math.abs( x[ p + 2 ] - y[ p + 2 ] ) > 6 ) differ ++;
			assert.ok( differ <= size * size * 0.005, `${name} ${reference.results[ i ].mode} (${reference.results[ i ].hybridFlag}): ${differ} of ${size * size} pixels differ` );

		}

	}

} );

/** A Radiance .hdr (flat RGBE, top row first) of a smooth pattern that tells up from down and east from west. */
function writeTestHdr( file, width = 128, height = 64 ) {

	const header = Buffer.from( `#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y ${height} +X ${width}\n`, 'ascii' );
	const pixels = Buffer.alloc( 4 * width * height );
	for ( let y = 0; y < height; y ++ ) {

		for ( let x = 0; x < width; x ++ ) {

			const u = ( x + 0.5 ) / width, v = ( y + 0.5 ) / height;
			const rgb = [ 0.2 + 1.5 * ( 1 - v ) ** 2, 0.1 + 0.8 * ( 0.5 + 0.5 * Math.sin( 2 * Math.PI * u ) ), 0.15 + 0.6 * v * ( 0.5 + 0.5 * Math.cos( 4 * Math.PI * u ) ) ];
			const max = Math.max( ...rgb );
			const e = Math.ceil( Math.log2( max ) + 1e-9 );
			const scale = 256 / 2 ** e;
			const o = 4 * ( y * width + x );
			for ( let c = 0; c < 3; c ++ ) pixels[ o + c ] = Math.min( 255, Math.floor( rgb[ c ] * scale ) );
			pixels[ o + 3 ] = e + 128;

		}

	}

	fs.writeFileSync( file, Buffer.concat( [ header, pixels ] ) );

}

test( 'a Radiance .hdr environment through three\'s HDRLoader matches the CPU', { skip, timeout: 300_000 }, async () => {

	const hdr = path.join( OUT, 'pattern.hdr' );
	writeTestHdr( hdr );
	const glb = path.join( OUT, 'sphere.glb' );
	mirrorbake( 'export', 'sphere', '-o', glb );
	const camera = { origin: [ 0.8, 1.2, 3.2 ], target: [ 0, 0, 0 ], up: [ 0, 1, 0 ], fov: 40 };
	const size = 256;
	const mask = path.join( OUT, 'pattern_mask.png' );
	mirrorbake( 'render', glb, '--mode', 'envmap', '--env', hdr, ...cameraArgs( camera ), '--size', `${size}x${size}`, '--spp', 1, '-o', path.join( OUT, 'pattern_cpu.png' ), '--mask', mask );
	const r = await harness.render( { glb: '/out/sphere.glb', env: '/out/pattern.hdr', modes: [ 'envmap' ], camera, width: size, height: size } );
	const web = path.join( OUT, 'pattern_web.png' );
	fs.writeFileSync( web, encodePng( size, size, Buffer.from( r.results[ 0 ].pixels, 'base64' ) ) );
	// The whole image: the background shows the map directly, the sphere all of it mirrored
	const metrics = JSON.parse( mirrorbake( 'compare', web, path.join( OUT, 'pattern_cpu.png' ), '--mask', mask ) );
	assert.ok( metrics.psnr_db >= MIN_PSNR_DB && metrics.psnr_masked_db >= MIN_PSNR_DB, JSON.stringify( metrics ) );

} );

test( 'hybrid draws the same image in one pass and in its stencil passes', { skip, timeout: 300_000 }, async () => {

	const scene = scenes[ 0 ];
	// The table flag (teapot.glb has no masks) and the direction masks
	const masks = path.join( OUT, `${scene.name}_masks.glb` );
	if ( ! fs.existsSync( masks ) ) mirrorbake( 'export', scene.mesh, '--masks', '-o', masks );
	for ( const [ glb, flag ] of [ [ `${scene.name}.glb`, 'table' ], [ `${scene.name}_masks.glb`, 'conservative' ] ] ) {

		const base = { glb: `/out/${glb}`, env: `/env/${scene.env}.exr`, modes: [ 'hybrid' ], camera: scene.camera, width: 192, height: 192 };
		const passes = await harness.render( { ...base, hybridStencil: true } );
		const single = await harness.render( { ...base, hybridStencil: false } );
		assert.equal( passes.results[ 0 ].hybridFlag, flag );
		const differ = differingPixels( Buffer.from( passes.results[ 0 ].pixels, 'base64' ), Buffer.from( single.results[ 0 ].pixels, 'base64' ) );
		assert.equal( differ, 0, `${glb}: ${differ} pixels differ` );

	}

	assert.deepEqual( harness.errors, [] );

} );
