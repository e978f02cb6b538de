// The MIRRORBAKE_self_reflection reader (src/MirrorBakeTable.js) against what the Rust side
// writes: `mirrorbake export` GLBs decode, sample for sample, to the same k and exit index as
// the `paper` table file of the same bake, and carry its direction masks byte for byte;
// Khronos' glTF-Validator finds no error in them; and damaged or mismatched extensions are
// refused with a message naming what is wrong.
import { test, before } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import validator from 'gltf-validator';
import { MirrorBakeTable, MirrorBakeError, crc32 } from '../src/MirrorBakeTable.js';
import { parseGlb, tableInputs, writeGlb } from './helpers/glb.mjs';
import { mirrorbake, mirrorbakeFails, WEB_ROOT } from './helpers/cli.mjs';

const OUT = path.join( WEB_ROOT, 'test/out/table' );

/**
 * A `paper` (v2, dense, raw) table file, with or without direction masks: k and exit of every
 * sample, and the masks' sections (docs/table-format.md).
 */
function readDenseTable( bytes ) {

	const d = new DataView( bytes.buffer, bytes.byteOffset, bytes.byteLength );
	assert.equal( new TextDecoder().decode( bytes.subarray( 0, 8 ) ), 'MIRRBAKE' );
	assert.equal( d.getUint32( 8, true ), 2 );
	const encoding = d.getUint32( 12, true );
	assert.ok( encoding === 0 || encoding === 1 << 9, 'dense+latlong16+raw+full, masks or not' );
	const sections = encoding ? 4 : 2;
	const size = ( i ) => Number( d.getBigUint64( 96 + 16 * i, true ) );
	const vertices = d.getUint32( 24, true ), samples = d.getUint32( 44, true );
	const n = vertices * samples;
	const at = 96 + 16 * sections;
	const k = bytes.subarray( at, at + n );
	const lo = bytes.subarray( at + n, at + 2 * n ), hi = bytes.subarray( at + 2 * n, at + 3 * n );
	const u32 = ( start, length ) => new Uint32Array( bytes.buffer.slice( bytes.byteOffset + start, bytes.byteOffset + start + length ) );
	const masks = encoding ? { index: u32( at + 3 * n, size( 2 ) ), words: u32( at + 3 * n + size( 2 ), size( 3 ) ) } : null;
	return { vertices, samples, k, exit: ( i ) => lo[ i ] | ( hi[ i ] << 8 ), fingerprint: d.getBigUint64( 16, true ), masks };

}

let teapot, paper, report;
before( () => {

	fs.mkdirSync( OUT, { recursive: true } );
	// With hybrid's direction masks, which both exports then carry
	report = JSON.parse( mirrorbake( 'bake', 'teapot', '--preset', 'paper', '--masks', '--json', '-o', path.join( OUT, 'teapot_paper.mbt' ) ) );
	mirrorbake( 'export', 'teapot', '--table', path.join( OUT, 'teapot_paper.mbt' ), '-o', path.join( OUT, 'teapot.glb' ) );
	mirrorbake( 'export', 'teapot', '--table', path.join( OUT, 'teapot_paper.mbt' ), '--preset', 'flags', '-o', path.join( OUT, 'teapot_flags.glb' ) );
	teapot = fs.readFileSync( path.join( OUT, 'teapot.glb' ) );
	paper = readDenseTable( fs.readFileSync( path.join( OUT, 'teapot_paper.mbt' ) ) );

} );

function load( bytes ) {

	const { ext, views, mesh } = tableInputs( parseGlb( bytes ) );
	return new MirrorBakeTable( ext, views, mesh );

}

test( 'every sample decodes to the Rust table\'s k and exit', () => {

	const table = load( teapot );
	assert.equal( table.vertexCount, paper.vertices );
	assert.equal( table.sampleCount, paper.samples );
	assert.equal( table.maxBounces, 8 );
	assert.equal( BigInt( '0x' + table.meshFingerprint ), paper.fingerprint );
	let mismatches = 0;
	for ( let v = 0; v < paper.vertices; v ++ ) {

		for ( let s = 0; s < paper.samples; s ++ ) {

			const i = v * paper.samples + s;
			const { k, exit } = table.sample( v, s );
			if ( k !== paper.k[ i ] || ( k >= 2 && exit !== paper.exit( i ) ) ) mismatches ++;

		}

	}

	assert.equal( mismatches, 0 );
	assert.deepEqual( table.kHistogram(), report.k_histogram );
	// Vertices whose samples all have k = 1 are flagged so the shaders skip them
	const selfReflecting = table.vertexSelfReflects.reduce( ( a, b ) => a + b, 0 );
	assert.ok( selfReflecting > 0 && selfReflecting < table.vertexCount, `${selfReflecting} of ${table.vertexCount}` );

} );

test( 'a flag-only export keeps exactly the k ≠ 1 flags', () => {

	const table = load( fs.readFileSync( path.join( OUT, 'teapot_flags.glb' ) ) );
	assert.equal( table.flagOnly, true );
	assert.equal( table.entries.length, 0 );
	for ( let v = 0; v < paper.vertices; v += 7 ) {

		for ( let s = 0; s < paper.samples; s ++ ) assert.equal( table.sample( v, s ).k === 1, paper.k[ v * paper.samples + s ] === 1 );

	}

} );

test( 'the direction masks are the table file\'s, byte for byte', () => {

	assert.ok( paper.masks, 'bake --masks wrote masks' );
	for ( const name of [ 'teapot.glb', 'teapot_flags.glb' ] ) {

		const { directionMasks: m } = load( fs.readFileSync( path.join( OUT, name ) ) );
		assert.ok( m, `${name} carries directionMasks` );
		assert.deepEqual( m.index, paper.masks.index, name );
		assert.deepEqual( m.words, paper.masks.words, name );
		assert.equal( m.entries, paper.masks.words.length / 8 );
		assert.equal( m.index.length, 2 * 25440 );
		// The teapot has every kind: empty, full and partial masks
		for ( const e of [ 0, 1 ] ) assert.ok( m.index.includes( e ), `entry ${e} used` );
		assert.ok( m.entries > 2 );

	}

	// A file without the field (an older export) has none, and is otherwise read as before
	const inputs = tableInputs( parseGlb( teapot ) );
	delete inputs.ext.directionMasks;
	delete inputs.views.directionMasks;
	assert.equal( new MirrorBakeTable( inputs.ext, inputs.views, inputs.mesh ).directionMasks, null );

} );

test( 'damaged direction masks are refused, naming the field', () => {

	const refuse = ( change, pattern ) => {

		const inputs = tableInputs( parseGlb( teapot ) );
		const m = inputs.ext.directionMasks;
		const index = new Uint32Array( inputs.views.directionMasks.index ), words = new Uint32Array( inputs.views.directionMasks.words );
		// reseal(): the crc made right again, so that the check after it is the one tested
		change( { ...inputs, m, index, words, reseal: () => m.crc32 = crc32( [ index, words ] ) } );
		assert.throws( () => new MirrorBakeTable( inputs.ext, inputs.views, inputs.mesh ), ( e ) => e instanceof MirrorBakeError && pattern.test( e.message ), String( pattern ) );

	};

	const { entries } = load( teapot ).directionMasks;
	const [ indexBytes, wordBytes ] = [ 8 * 25440, 32 * entries ];
	refuse( ( t ) => t.m.grid = 8, /directionMasks\.grid is 8; this reader reads 16 × 16 cells/ );
	refuse( ( t ) => delete t.m.grid, /directionMasks\.grid is missing or not a whole number/ );
	refuse( ( t ) => t.ext.directionMasks = [], /directionMasks\.grid is missing/ );
	refuse( ( t ) => t.ext.directionMasks = 'yes', /directionMasks is not an object/ );
	refuse( ( t ) => t.m.entries = 1, /directionMasks\.entries is 1; the pool starts with the empty and the full mask/ );
	refuse( ( t ) => t.m.entries += 1, new RegExp( `directionMasks\\.words: ${wordBytes} bytes, but the counts need ${wordBytes + 32}` ) );
	refuse( ( t ) => t.views.directionMasks.index = t.views.directionMasks.index.slice( 8 ), new RegExp( `directionMasks\\.index: ${indexBytes - 8} bytes, but the counts need ${indexBytes}` ) );
	refuse( ( t ) => t.views.directionMasks.words = t.views.directionMasks.words.slice( 0, - 32 ), new RegExp( `directionMasks\\.words: ${wordBytes - 32} bytes, but the counts need ${wordBytes}` ) );
	refuse( ( t ) => delete t.views.directionMasks.index, /directionMasks\.index names no buffer view/ );
	refuse( ( t ) => t.m.words = 'words', /directionMasks\.words names no buffer view/ );
	refuse( ( t ) => t.m.crc32 ^= 1, /directionMasks: the mask buffers fail their checksum \(crc32\)/ );
	refuse( ( t ) => t.words[ 100 ] ^= 1, /directionMasks: the mask buffers fail their checksum/ );
	refuse( ( t ) => delete t.m.crc32, /directionMasks\.crc32 is missing or not a whole number/ );
	refuse( ( t ) => {

		t.words[ 3 ] = 1;
		t.reseal();

	}, /directionMasks\.words: pool entries 0 and 1 must be the empty and the full mask/ );
	refuse( ( t ) => {

		t.words[ 8 + 7 ] = 0xfffffffe;
		t.reseal();

	}, /pool entries 0 and 1 must be the empty and the full mask/ );
	refuse( ( t ) => {

		t.index[ 7 ] = t.m.entries;
		t.reseal();

	}, new RegExp( `directionMasks\\.index: triangle 3 side 1 names mask ${entries} of a pool of ${entries}` ) );

} );

test( 'the Rust reader refuses the same damaged masks', () => {

	// grid 8 and a flipped pool bit: both readers name directionMasks
	const masks = ( glb ) => glb.json.meshes[ 0 ].primitives[ 0 ].extensions.MIRRORBAKE_self_reflection.directionMasks;
	const variants = {
		grid: [ ( glb ) => masks( glb ).grid = 8, /directionMasks\.grid is 8/ ],
		crc: [ ( glb ) => masks( glb ).crc32 ^= 1, /directionMasks.*checksum.*crc32/ ],
	};
	for ( const [ name, [ change, pattern ] ] of Object.entries( variants ) ) {

		const glb = parseGlb( teapot );
		change( glb );
		const bytes = writeGlb( glb.json, Buffer.from( glb.bin ) );
		const file = path.join( OUT, `teapot_bad_${name}.glb` );
		fs.writeFileSync( file, bytes );
		assert.throws( () => load( bytes ), pattern );
		const r = mirrorbakeFails( 'render', file, '--mode', 'hybrid', '--size', '8x8', '-o', path.join( OUT, 'refused.png' ) );
		assert.match( r.stderr, pattern, name );

	}

} );

test( 'Khronos glTF-Validator reports no errors or warnings', async () => {

	for ( const name of [ 'teapot.glb', 'teapot_flags.glb' ] ) {

		const result = await validator.validateBytes( new Uint8Array( fs.readFileSync( path.join( OUT, name ) ) ) );
		const problems = result.issues.messages.filter( ( m ) => m.severity <= 1 );
		assert.deepEqual( problems, [], `${name}: ${JSON.stringify( problems )}` );
		// The one info we expect: the validator does not know our (unregistered) extension
		assert.ok( result.issues.messages.some( ( m ) => m.code === 'UNSUPPORTED_EXTENSION' ) );

	}

} );

test( 'damaged or mismatched extensions are refused, naming the field', () => {

	const refuse = ( change, pattern ) => {

		const inputs = tableInputs( parseGlb( teapot ) );
		change( inputs );
		assert.throws( () => new MirrorBakeTable( inputs.ext, inputs.views, inputs.mesh ), ( e ) => e instanceof MirrorBakeError && pattern.test( e.message ), String( pattern ) );

	};

	refuse( ( t ) => {

		t.ext.version = 2;

	}, /version 2 is not supported/ );
	refuse( ( t ) => {

		t.views.entries = t.views.entries.slice( 0, 1000 );

	}, /entries: 1000 bytes/ );
	refuse( ( t ) => {

		delete t.views.mask;

	}, /mask names no buffer view/ );
	refuse( ( t ) => {

		t.mesh.position = t.mesh.position.slice( 3 );

	}, /vertexCount is 12802, but the mesh has 12801/ );
	refuse( ( t ) => {

		t.mesh.position = t.mesh.position.slice();
		t.mesh.position[ 100 ] += 0.01;

	}, /not the one the table was baked from/ );
	refuse( ( t ) => {

		const e = new Uint32Array( t.views.entries );
		e[ 5 ] ^= 1;

	}, /checksum/ );
	refuse( ( t ) => {

		t.ext.maxBounces = 'eight';

	}, /maxBounces is missing or not a whole number/ );
	refuse( ( t ) => {

		t.ext.contents = 'partial';

	}, /contents is "partial"/ );

} );

test( 'crc32 is IEEE CRC-32', () => {

	assert.equal( crc32( [ new TextEncoder().encode( '123456789' ) ] ), 0xcbf43926 );

} );

test( 'mirrorbake export refuses a bad mesh or a table of another mesh, leaving no file', () => {

	const out = path.join( OUT, 'refused.glb' );
	fs.rmSync( out, { force: true } );
	const bad = path.join( OUT, 'bad.obj' );
	fs.writeFileSync( bad, 'v 0 0 0\nv 1 0 0\nf 1 2 9\n' );
	let r = mirrorbakeFails( 'export', bad, '-o', out );
	assert.equal( r.status, 1 );
	assert.match( r.stderr, /bad\.obj/ );
	r = mirrorbakeFails( 'export', 'sphere', '--table', path.join( OUT, 'teapot_paper.mbt' ), '-o', out );
	assert.match( r.stderr, /baked from another mesh/ );
	r = mirrorbakeFails( 'export', 'sphere', '--table', path.join( OUT, 'missing.mbt' ), '-o', out );
	assert.match( r.stderr, /missing\.mbt/ );
	assert.equal( fs.existsSync( out ), false );
	assert.deepEqual( fs.readdirSync( OUT ).filter( ( f ) => f.includes( 'tmp' ) ), [], 'no temporary file left behind' );

} );
