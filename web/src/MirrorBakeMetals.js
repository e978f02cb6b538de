/**
 * Metals (docs/metals.md; mirrorbake_core::material): the perfect mirror, or a conductor whose
 * complex index of refraction η + i·k per RGB channel gives the Fresnel reflectance that
 * multiplies every reflection on the object. The presets are the CLI's `--metal` presets, R, G
 * and B standing for 650, 550 and 450 nm.
 */

/** @type {Readonly<Record<string, { eta: number[], k: number[] } | null>>} */
export const METALS = Object.freeze( {
	mirror: null,
	gold: { eta: [ 0.183, 0.421, 1.373 ], k: [ 3.424, 2.346, 1.770 ] },
	copper: { eta: [ 0.200, 0.924, 1.102 ], k: [ 3.912, 2.452, 2.142 ] },
	silver: { eta: [ 0.16262, 0.14512, 0.13550 ], k: [ 4.0728, 3.1900, 2.1997 ] },
	aluminium: { eta: [ 1.5196, 0.96565, 0.53124 ], k: [ 7.6635, 6.4581, 5.0699 ] },
	chrome: { eta: [ 3.6400, 2.9008, 1.9906 ], k: [ 4.3511, 4.2311, 3.7505 ] },
} );

/**
 * A metal as `{ eta, k }` (three numbers each), or null for the mirror, from a preset name or an
 * `{ eta, k }` object. Throws a clear Error otherwise (an unknown name lists the presets).
 * @param {string | { eta: ArrayLike<number>, k: ArrayLike<number> } | null | undefined} metal
 * @returns {{ eta: number[], k: number[] } | null}
 */
export function resolveMetal( metal ) {

	if ( metal === null || metal === undefined ) return null;
	if ( typeof metal === 'string' ) {

		const name = metal.trim().toLowerCase() === 'aluminum' ? 'aluminium' : metal.trim().toLowerCase();
		if ( ! Object.hasOwn( METALS, name ) ) throw new Error( `unknown metal '${metal}': the presets are ${Object.keys( METALS ).join( ', ' )}` );
		const preset = METALS[ name ];
		return preset && { eta: [ ...preset.eta ], k: [ ...preset.k ] };

	}

	const channels = [ 'red', 'green', 'blue' ];
	const parts = {};
	for ( const what of [ 'eta', 'k' ] ) {

		const v = Array.from( metal[ what ] ?? [] );
		if ( v.length !== 3 ) throw new Error( `metal.${what}: expected three numbers (R, G, B)` );
		const bad = v.findIndex( ( x ) => typeof x !== 'number' || ! Number.isFinite( x ) || x < 0 );
		if ( bad >= 0 ) throw new Error( `metal.${what} = ${v.join( ',' )}: the ${channels[ bad ]} channel must be a finite number ≥ 0` );
		parts[ what ] = v;

	}

	const zero = [ 0, 1, 2 ].find( ( c ) => parts.eta[ c ] === 0 && parts.k[ c ] === 0 );
	if ( zero !== undefined ) throw new Error( `metal: eta and k are both 0 in the ${channels[ zero ]} channel: no conductor has that index` );
	return { eta: parts.eta, k: parts.k };

}

/**
 * The full unpolarised conductor Fresnel reflectance of one channel at cos θ = `c` (SPEC
 * "Metals"), as the shaders evaluate it.
 */
export function fresnelConductor( c, n, k ) {

	c = Math.min( Math.max( c, 0 ), 1 );
	const c2 = c * c, s2 = 1 - c2;
	const t = n * n - k * k - s2;
	const a2b2 = Math.sqrt( t * t + 4 * n * n * k * k );
	const a = Math.sqrt( Math.max( ( a2b2 + t ) / 2, 0 ) );
	const rs = ( a2b2 + c2 - 2 * a * c ) / ( a2b2 + c2 + 2 * a * c );
	const acS2 = 2 * a * c * s2;
	const rp = rs * ( a2b2 * c2 + s2 * s2 - acS2 ) / ( a2b2 * c2 + s2 * s2 + acS2 );
	const f = ( rs + rp ) / 2;
	return Number.isFinite( f ) ? f : 1;

}
