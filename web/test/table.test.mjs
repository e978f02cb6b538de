// The MIRRORBAKE_self_reflection reader (src/MirrorBakeTable.js) against what the Rust side
// writes: `mirrorbake export` GLBs decode, sample for sample, to the same k and exit index as
// the `paper` table file of the same bake; Khronos' glTF-Validator finds no error in them; and
// damaged or mismatched extensions are refused with a message naming what is wrong.
import { test, before } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import validator from 'gltf-validator';
import { MirrorBakeTable, MirrorBakeError, crc32 } from '../src/MirrorBakeTable.js';
import { parseGlb, tableInputs } from './helpers/glb.mjs';
import { mirrorbake, mirrorbakeFails, WEB_ROOT } from './helpers/cli.mjs';

const OUT = path.join( WEB_ROOT, 'test/out/table' );

/** A `paper` (v2, dense, raw) table file: k and exit of every sample (docs/table-format.md). */
function readDenseTable( bytes ) {

	const d = new DataView( bytes.buffer, bytes.byteOffset, bytes.byteLength );
	assert.equal( new TextDecoder().decode( bytes.subarray( 0, 8 ) ), 'MIRRBAKE' );
	assert.equal( d.getUint32( 8, true ), 2 );
	assert.equal( d.getUint32( 12, true ), 0, 'dense+latlong16+raw+full' );
	const vertices = d.getUint32( 24, true ), samples = d.getUint32( 44, true );
	const n = vertices * samples;
	const k = bytes.subarray( 96 + 32, 96 + 32 + n );
	const lo = bytes.subarray( 96 + 32 + n, 96 + 32 + 2 * n ), hi = bytes.subarray( 96 + 32 + 2 * n, 96 + 32 + 3 * n );
	return { vertices, samples, k, exit: ( i ) => lo[ i ] | ( hi[ i ] << 8 ), fingerprint: d.getBigUint64( 16, true ) };

}

let teapot, paper, report;
before( () => {

	fs.mkdirSync( OUT, { recursive: true } );
	report = JSON.parse( mirrorbake( 'bake', 'teapot', '--preset', 'paper', '--json', '-o', path.join( OUT, 'teapot_paper.mbt' ) ) );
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
