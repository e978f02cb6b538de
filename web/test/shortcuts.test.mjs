// table-pixel's shortcuts (src/MirrorBakeShortcuts.js) against the lookup they skip: a cell's
// bit is set exactly where the four corners of the cell the shaders' mbCell finds are all
// k = 1, and a direction a vertex's cone leaves out (above its tangent plane) always lies in
// such a cell, including directions just inside and around every cell with a k ≠ 1 corner.
// mbCell is ported here in f64, statement for statement.
import { test, before } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { MirrorBakeTable } from '../src/MirrorBakeTable.js';
import { cellWordsPerVertex, k1CellBits, k1Cones, vertexFrame, CONE_HOLDS_EVERYTHING, CONE_HOLDS_NOTHING } from '../src/MirrorBakeShortcuts.js';
import { parseGlb, tableInputs } from './helpers/glb.mjs';
import { mirrorbake, WEB_ROOT } from './helpers/cli.mjs';

const OUT = path.join( WEB_ROOT, 'test/out/shortcuts' );
const HALF_PI = Math.PI / 2, TAU = 2 * Math.PI;

/** mbCell (table.glsl.js): local direction w → the four corner samples and the cell's number. */
function cellOf( table, w ) {

	const { sampleAzimuths: azimuths, sampleRings: rings } = table;
	const l = Math.hypot( ...w );
	const [ x, y, z ] = l > 0 ? w.map( ( c ) => c / l ) : [ 0, 0, 1 ];
	const theta = Math.acos( Math.min( Math.max( z, 0 ), 1 ) );
	let phi = Math.atan2( y, x );
	if ( phi < 0 ) phi += TAU;
	const a = phi / ( TAU / azimuths );
	const a0 = ( ( Math.floor( a ) % azimuths ) + azimuths ) % azimuths, a1 = ( a0 + 1 ) % azimuths;
	const sample = ( r, az ) => r < 0 ? 0 : 1 + r * azimuths + az;
	if ( rings === 1 ) return { index: [ 0, 0, sample( 0, a0 ), sample( 0, a1 ) ], cell: a0 };
	const c = Math.min( Math.max( theta / ( HALF_PI / rings ) - 1, - 1 ), rings - 1 );
	const r0 = Math.max( Math.min( Math.floor( c ), rings - 2 ), - 1 );
	return { index: [ sample( r0, a0 ), sample( r0, a1 ), sample( r0 + 1, a0 ), sample( r0 + 1, a1 ) ], cell: ( r0 + 1 ) * azimuths + a0 };

}

/** A small deterministic generator (xorshift32), numbers in [0, 1). */
function random( seed ) {

	let s = seed >>> 0 || 1;
	return () => {

		s ^= s << 13; s >>>= 0;
		s ^= s >>> 17;
		s ^= s << 5; s >>>= 0;
		return s / 2 ** 32;

	};

}

const dot = ( a, b ) => a[ 0 ] * b[ 0 ] + a[ 1 ] * b[ 1 ] + a[ 2 ] * b[ 2 ];

let table, mesh, bits, cones;
before( () => {

	fs.mkdirSync( OUT, { recursive: true } );
	mirrorbake( 'bake', 'teapot', '-o', path.join( OUT, 'teapot.mbt' ) );
	mirrorbake( 'export', 'teapot', '--table', path.join( OUT, 'teapot.mbt' ), '-o', path.join( OUT, 'teapot.glb' ) );
	const inputs = tableInputs( parseGlb( fs.readFileSync( path.join( OUT, 'teapot.glb' ) ) ) );
	table = new MirrorBakeTable( inputs.ext, inputs.views, inputs.mesh );
	mesh = inputs.mesh;
	bits = k1CellBits( table );
	cones = k1Cones( table, bits, mesh.normal, mesh.tangent );

} );

const bit = ( v, cell ) => ( ( bits[ v * cellWordsPerVertex( table ) + ( cell >>> 5 ) ] >>> ( cell & 31 ) ) & 1 ) === 1;
const allK1 = ( v, index ) => index.every( ( s ) => table.sample( v, s ).k === 1 );

test( 'a cell\'s bit is set exactly where the four corners of the cell mbCell finds are k = 1', () => {

	const next = random( 7 );
	let set = 0, checked = 0;
	for ( let v = 0; v < table.vertexCount; v += 3 ) {

		if ( ! table.vertexSelfReflects[ v ] ) continue;
		for ( let i = 0; i < 40; i ++ ) {

			// Uniform over the upper hemisphere, and a few below the horizon (they clamp onto it)
			const z = 1.1 * next() - 0.1, phi = TAU * next(), s = Math.sqrt( Math.max( 0, 1 - z * z ) );
			const { index, cell } = cellOf( table, [ s * Math.cos( phi ), s * Math.sin( phi ), z ] );
			assert.equal( bit( v, cell ), allK1( v, index ), `vertex ${v}, cell ${cell}` );
			set += bit( v, cell );
			checked ++;

		}

	}

	// Both answers are common: the test sees set and clear bits alike
	assert.ok( set > 0.3 * checked && set < 0.95 * checked, `${set} of ${checked} set` );

} );

test( 'a direction a vertex\'s cone leaves out lies in a cell with four k = 1 corners', () => {

	const { sampleAzimuths: azimuths, sampleRings: rings } = table;
	const dTheta = HALF_PI / rings, dPhi = TAU / azimuths;
	const next = random( 11 );
	let coned = 0, everything = 0, nothing = 0, near = 0, nearCleared = 0, sphere = 0, sphereCleared = 0;
	for ( let v = 0; v < table.vertexCount; v ++ ) {

		const cos = cones[ 4 * v + 3 ];
		if ( cos === CONE_HOLDS_NOTHING ) {

			nothing ++;
			assert.equal( table.vertexSelfReflects[ v ], 0 );
			continue;

		}

		if ( cos === CONE_HOLDS_EVERYTHING ) {

			everything ++;
			continue;

		}

		coned ++;
		if ( v % 4 ) continue;
		const axis = [ cones[ 4 * v ], cones[ 4 * v + 1 ], cones[ 4 * v + 2 ] ];
		const { t, b, n } = vertexFrame( mesh.normal, mesh.tangent, v );
		const toWorld = ( w ) => [ 0, 1, 2 ].map( ( i ) => t[ i ] * w[ 0 ] + b[ i ] * w[ 1 ] + n[ i ] * w[ 2 ] );
		const toLocal = ( d ) => [ dot( d, t ), dot( d, b ), dot( d, n ) ];
		const check = ( wo ) => {

			if ( ! ( dot( wo, axis ) < cos && dot( wo, n ) >= 0 ) ) return false;
			const { index, cell } = cellOf( table, toLocal( wo ) );
			assert.ok( allK1( v, index ), `vertex ${v}: the cone leaves out ${wo}, in cell ${cell} with a k ≠ 1 corner` );
			return true;

		};

		// Points in and around (by a fifth of a cell) every cell with a k ≠ 1 corner
		for ( let c = 0; c < rings * azimuths; c ++ ) {

			if ( bit( v, c ) ) continue;
			const j = Math.floor( c / azimuths ), a = c % azimuths;
			for ( let i = 0; i < 6; i ++ ) {

				const theta = Math.min( HALF_PI, Math.max( 0, ( j - 0.2 + 1.4 * next() ) * dTheta ) ), phi = ( a - 0.2 + 1.4 * next() ) * dPhi;
				const wo = toWorld( [ Math.sin( theta ) * Math.cos( phi ), Math.sin( theta ) * Math.sin( phi ), Math.cos( theta ) ] );
				near ++;
				nearCleared += check( wo );

			}

		}

		// And uniform over the sphere
		for ( let i = 0; i < 40; i ++ ) {

			const z = 2 * next() - 1, phi = TAU * next(), s = Math.sqrt( 1 - z * z );
			sphere ++;
			sphereCleared += check( [ s * Math.cos( phi ), s * Math.sin( phi ), z ] );

		}

	}

	// Most self-reflecting vertices get a cone, and a cone clears much of the sphere: the test
	// checks real cones, not ones that hold everything
	assert.ok( coned > 0.9 * ( coned + everything ), `${coned} cones, ${everything} holding everything` );
	assert.ok( nothing > 0 && sphereCleared > 0.1 * sphere, `${sphereCleared} of ${sphere} directions cleared` );
	assert.ok( near > 10_000 && nearCleared < near, `${nearCleared} of ${near} directions near k ≠ 1 cells cleared` );

} );

test( 'a vertex with one cell of k ≠ 1 corners gets a cone that holds the whole cell', () => {

	// Every cell of the paper's layout in turn, alone: the axis is then the cell's centre, whose
	// cosine with itself can round past 1 (a first version then dropped the cell's ring and made
	// a cone of 1e-3 rad for 45 of the 256)
	const [ azimuths, rings ] = [ 16, 16 ];
	const dTheta = HALF_PI / rings, dPhi = TAU / azimuths;
	const lone = { sampleAzimuths: azimuths, sampleRings: rings, vertexCount: 1, vertexSelfReflects: [ 1 ] };
	for ( let c = 0; c < azimuths * rings; c ++ ) {

		const bits = new Uint32Array( cellWordsPerVertex( lone ) ).fill( 0xffffffff );
		bits[ c >>> 5 ] &= ~ ( 1 << ( c & 31 ) );
		const cone = k1Cones( lone, bits, [ 0, 0, 1 ], [ 1, 0, 0, 1 ] );
		const [ j, a ] = [ Math.floor( c / azimuths ), c % azimuths ];
		for ( const [ ft, fp ] of [ [ 0, 0 ], [ 0, 1 ], [ 1, 0 ], [ 1, 1 ], [ 0.5, 0.5 ] ] ) {

			const theta = ( j + ft ) * dTheta, phi = ( a + fp ) * dPhi;
			const wo = [ Math.sin( theta ) * Math.cos( phi ), Math.sin( theta ) * Math.sin( phi ), Math.cos( theta ) ];
			assert.ok( ! ( dot( wo, cone ) < cone[ 3 ] ), `cell ${c}: the cone leaves out its point (${ft}, ${fp})` );

		}

	}

} );
