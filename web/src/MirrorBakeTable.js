/**
 * The MIRRORBAKE_self_reflection glTF extension, parsed and checked (docs/gltf-extension.md in
 * the mirrorbake repository). Pure JavaScript, no three.js: it turns the extension's JSON and
 * buffer views into typed arrays that a material uploads as integer textures, and refuses
 * anything that does not add up, with a message saying which field is wrong.
 */

export const EXTENSION_NAME = 'MIRRORBAKE_self_reflection';
/** The only version this reader accepts. */
export const EXTENSION_VERSION = 1;
/** k of a sample whose path is still on the object after K reflections (black). */
export const TRAPPED = 0;
/** Cells per side of the direction masks' hemi-octahedral square (mirrorbake_core::visibility::GRID). */
const MASK_GRID = 16;
/** u32 words per direction mask: one bit per cell. */
const MASK_WORDS = MASK_GRID * MASK_GRID / 32;

/** Why a baked table could not be used; the object falls back to environment mapping. */
export class MirrorBakeError extends Error {

	constructor( message ) {

		super( `${EXTENSION_NAME}: ${message}` );
		this.name = 'MirrorBakeError';

	}

}

// CRC-32 (IEEE 802.3, as zlib and Rust's crc32fast): 12 lines here rather than a dependency that
// every page would have to map in its import map.
let crcTable = null;
export function crc32( chunks ) {

	if ( crcTable === null ) {

		crcTable = new Uint32Array( 256 );
		for ( let n = 0; n < 256; n ++ ) {

			let c = n;
			for ( let k = 0; k < 8; k ++ ) c = c & 1 ? 0xedb88320 ^ ( c >>> 1 ) : c >>> 1;
			crcTable[ n ] = c >>> 0;

		}

	}

	let crc = 0xffffffff;
	for ( const chunk of chunks ) {

		const bytes = chunk instanceof Uint8Array ? chunk : new Uint8Array( chunk.buffer, chunk.byteOffset, chunk.byteLength );
		for ( let i = 0; i < bytes.length; i ++ ) crc = crcTable[ ( crc ^ bytes[ i ] ) & 0xff ] ^ ( crc >>> 8 );

	}

	return ( crc ^ 0xffffffff ) >>> 0;

}

function wholeNumber( obj, name, path = name ) {

	const v = obj?.[ name ];
	if ( ! Number.isSafeInteger( v ) || v < 0 ) throw new MirrorBakeError( `${path} is missing or not a whole number (got ${JSON.stringify( v )})` );
	return v;

}

function popcount( x ) {

	x = x - ( ( x >>> 1 ) & 0x55555555 );
	x = ( x & 0x33333333 ) + ( ( x >>> 2 ) & 0x33333333 );
	return ( Math.imul( ( x + ( x >>> 4 ) ) & 0x0f0f0f0f, 0x01010101 ) >>> 24 );

}

/**
 * The extension's `directionMasks` for a mesh of `triangles` triangles, checked as
 * DirectionMasks::validate and read_baked_glb check it.
 */
function readDirectionMasks( m, views, triangles ) {

	if ( m === null || typeof m !== 'object' ) throw new MirrorBakeError( 'directionMasks is not an object' );
	const grid = wholeNumber( m, 'grid', 'directionMasks.grid' );
	if ( grid !== MASK_GRID ) throw new MirrorBakeError( `directionMasks.grid is ${grid}; this reader reads ${MASK_GRID} × ${MASK_GRID} cells` );
	const entries = wholeNumber( m, 'entries', 'directionMasks.entries' );
	if ( entries < 2 ) throw new MirrorBakeError( `directionMasks.entries is ${entries}; the pool starts with the empty and the full mask` );
	const words = ( name, expected ) => {

		const view = views[ name ];
		if ( ! Number.isInteger( m[ name ] ) || ! view ) throw new MirrorBakeError( `directionMasks.${name} names no buffer view` );
		if ( view.byteLength !== 4 * expected ) throw new MirrorBakeError( `directionMasks.${name}: ${view.byteLength} bytes, but the counts need ${4 * expected}` );
		return new Uint32Array( view.slice( 0 ) );

	};

	const index = words( 'index', 2 * triangles );
	const pool = words( 'words', MASK_WORDS * entries );
	if ( crc32( [ index, pool ] ) !== wholeNumber( m, 'crc32', 'directionMasks.crc32' ) ) throw new MirrorBakeError( 'directionMasks: the mask buffers fail their checksum (crc32): the file is corrupt' );
	for ( let w = 0; w < MASK_WORDS; w ++ ) {

		if ( pool[ w ] !== 0 || pool[ MASK_WORDS + w ] !== 0xffffffff ) throw new MirrorBakeError( 'directionMasks.words: pool entries 0 and 1 must be the empty and the full mask' );

	}

	for ( let i = 0; i < index.length; i ++ ) {

		if ( index[ i ] >= entries ) throw new MirrorBakeError( `directionMasks.index: triangle ${i >>> 1} side ${i & 1} names mask ${index[ i ]} of a pool of ${entries}` );

	}

	return { index, words: pool, entries };

}

/** A baked self-reflection table in the extension's texture layout. */
export class MirrorBakeTable {

	/**
	 * @param {object} ext the extension object of the mesh primitive
	 * @param {{mask: ArrayBuffer, wordOffsets?: ArrayBuffer, entries?: ArrayBuffer, directionMasks?: {index?: ArrayBuffer, words?: ArrayBuffer}}} views
	 *   the buffer views the extension names
	 * @param {{position: Float32Array, normal: Float32Array, tangent: Float32Array, index: Uint32Array}} mesh
	 *   the primitive's accessors, as stored (checked against meshCrc32)
	 */
	constructor( ext, views, mesh ) {

		if ( ext === null || typeof ext !== 'object' ) throw new MirrorBakeError( 'the extension is not an object' );
		const version = wholeNumber( ext, 'version' );
		if ( version !== EXTENSION_VERSION ) throw new MirrorBakeError( `version ${version} is not supported (this reader reads version ${EXTENSION_VERSION})` );
		if ( ext.contents !== 'full' && ext.contents !== 'flagOnly' ) throw new MirrorBakeError( `contents is ${JSON.stringify( ext.contents )}; expected "full" or "flagOnly"` );
		if ( ext.sampleLayout?.kind !== 'latlong' || ext.exitDirections?.kind !== 'latlong' ) throw new MirrorBakeError( 'sampleLayout and exitDirections must be of kind "latlong"' );

		this.flagOnly = ext.contents === 'flagOnly';
		this.vertexCount = wholeNumber( ext, 'vertexCount' );
		this.sampleAzimuths = wholeNumber( ext.sampleLayout, 'azimuths', 'sampleLayout.azimuths' );
		this.sampleRings = wholeNumber( ext.sampleLayout, 'rings', 'sampleLayout.rings' );
		this.sampleCount = this.sampleAzimuths * this.sampleRings + 1;
		if ( this.sampleAzimuths < 3 || this.sampleRings < 1 || this.sampleAzimuths > 4096 || this.sampleRings > 4096 ) throw new MirrorBakeError( `sample layout ${this.sampleAzimuths} × ${this.sampleRings} is out of range` );
		if ( wholeNumber( ext.sampleLayout, 'count', 'sampleLayout.count' ) !== this.sampleCount ) throw new MirrorBakeError( `sampleLayout.count must be azimuths × rings + 1 = ${this.sampleCount}` );
		this.exitAzimuths = wholeNumber( ext.exitDirections, 'azimuths', 'exitDirections.azimuths' );
		this.exitRings = wholeNumber( ext.exitDirections, 'rings', 'exitDirections.rings' );
		this.exitCount = this.exitAzimuths * this.exitRings + 2;
		if ( this.exitAzimuths < 1 || this.exitRings < 1 || this.exitCount > 65536 ) throw new MirrorBakeError( `exit grid ${this.exitAzimuths} × ${this.exitRings} + 2 must hold 3 to 65,536 directions` );
		this.maxBounces = wholeNumber( ext, 'maxBounces' );
		if ( this.maxBounces < 1 || this.maxBounces > 255 ) throw new MirrorBakeError( `maxBounces ${this.maxBounces} is outside 1..255` );
		this.offsetScale = ext.offsetScale;
		if ( typeof this.offsetScale !== 'number' || ! ( this.offsetScale > 0 ) ) throw new MirrorBakeError( 'offsetScale must be a positive number' );
		this.wordsPerVertex = wholeNumber( ext, 'wordsPerVertex' );
		if ( this.wordsPerVertex !== Math.ceil( this.sampleCount / 32 ) ) throw new MirrorBakeError( `wordsPerVertex must be ⌈${this.sampleCount} / 32⌉` );
		this.flaggedSamples = wholeNumber( ext, 'flaggedSamples' );
		this.meshFingerprint = String( ext.meshFingerprint ?? '' );

		// The mesh must be the one the table was baked from
		if ( mesh.position.length !== 3 * this.vertexCount ) throw new MirrorBakeError( `vertexCount is ${this.vertexCount}, but the mesh has ${mesh.position.length / 3} vertices` );
		if ( ! mesh.normal || ! mesh.tangent || ! mesh.index ) throw new MirrorBakeError( 'the primitive needs NORMAL, TANGENT and indices' );
		const meshCrc = crc32( [ mesh.position, mesh.normal, mesh.tangent, mesh.index ] );
		if ( meshCrc !== wholeNumber( ext, 'meshCrc32' ) ) throw new MirrorBakeError( 'the mesh is not the one the table was baked from (meshCrc32 differs)' );

		// The table buffers: sizes, checksum, then the ranks
		const words = ( name, expected ) => {

			const view = views[ name ];
			if ( ! view ) throw new MirrorBakeError( `${name} names no buffer view` );
			if ( view.byteLength !== 4 * expected ) throw new MirrorBakeError( `${name}: ${view.byteLength} bytes, but the counts need ${4 * expected}` );
			return new Uint32Array( view.slice( 0 ) );

		};

		const rows = this.vertexCount * this.wordsPerVertex;
		this.mask = words( 'mask', rows );
		this.wordOffsets = this.flagOnly ? new Uint32Array( rows ) : words( 'wordOffsets', rows );
		this.entries = this.flagOnly || this.flaggedSamples === 0 ? new Uint32Array( 0 ) : words( 'entries', this.flaggedSamples );
		const dataCrc = crc32( this.flagOnly ? [ this.mask ] : [ this.mask, this.wordOffsets, this.entries ] );
		if ( dataCrc !== wholeNumber( ext, 'dataCrc32' ) ) throw new MirrorBakeError( 'the table buffers fail their checksum (dataCrc32): the file is corrupt' );

		let flagged = 0;
		const padBits = this.sampleCount % 32;
		for ( let i = 0; i < rows; i ++ ) {

			if ( ! this.flagOnly && this.wordOffsets[ i ] !== flagged ) throw new MirrorBakeError( `wordOffsets[${i}] is ${this.wordOffsets[ i ]}, expected ${flagged}` );
			if ( padBits && i % this.wordsPerVertex === this.wordsPerVertex - 1 && this.mask[ i ] >>> padBits ) throw new MirrorBakeError( `mask word ${i} sets bits past the vertex's ${this.sampleCount} samples` );
			flagged += popcount( this.mask[ i ] );

		}

		if ( flagged !== this.flaggedSamples ) throw new MirrorBakeError( `mask sets ${flagged} bits, but flaggedSamples is ${this.flaggedSamples}` );
		for ( let i = 0; i < this.entries.length; i ++ ) {

			const k = this.entries[ i ] >>> 16, exit = this.entries[ i ] & 0xffff;
			if ( k === 1 || k > this.maxBounces || ( k >= 2 && exit >= this.exitCount ) || ( k === TRAPPED && exit !== 0 ) ) throw new MirrorBakeError( `entries[${i}] = 0x${this.entries[ i ].toString( 16 )} is not a valid (k, exit) for K = ${this.maxBounces}` );

		}

		// Per vertex: does any sample self-reflect? (the renderers skip the lookup where none does)
		this.vertexSelfReflects = new Uint8Array( this.vertexCount );
		for ( let v = 0; v < this.vertexCount; v ++ ) {

			for ( let w = 0; w < this.wordsPerVertex; w ++ ) if ( this.mask[ v * this.wordsPerVertex + w ] ) this.vertexSelfReflects[ v ] = 1;

		}

		/**
		 * hybrid's direction masks (`directionMasks`, optional): `index[ 2 t + side ]` is the pool
		 * entry of triangle t's side (0 the winding's front), `words[ 8 e .. 8 e + 8 ]` entry e's
		 * 256 cell bits; entry 0 is the empty mask, 1 the full one. Null when the file has none.
		 * @type {{index: Uint32Array, words: Uint32Array, entries: number}|null}
		 */
		this.directionMasks = ext.directionMasks === undefined ? null : readDirectionMasks( ext.directionMasks, views.directionMasks ?? {}, mesh.index.length / 3 );

	}

	/**
	 * Sample `s` of vertex `v`: its reflection count k (0 = trapped; 0 also for any flagged
	 * sample of a flag-only table) and its exit index (meaningful for k ≥ 2).
	 * @returns {{k: number, exit: number}}
	 */
	sample( v, s ) {

		const word = v * this.wordsPerVertex + ( s >>> 5 ), bit = s & 31;
		const m = this.mask[ word ];
		if ( ( ( m >>> bit ) & 1 ) === 0 ) return { k: 1, exit: 0 };
		if ( this.flagOnly ) return { k: TRAPPED, exit: 0 };
		const e = this.entries[ this.wordOffsets[ word ] + popcount( m & ( ( 2 ** bit ) - 1 ) ) ];
		return { k: e >>> 16, exit: e & 0xffff };

	}

	/** Histogram of k over every sample: entry 0 counts trapped samples, entry k those with k reflections. */
	kHistogram() {

		const h = new Array( this.maxBounces + 1 ).fill( 0 );
		h[ 1 ] = this.vertexCount * this.sampleCount - this.flaggedSamples;
		if ( this.flagOnly ) {

			h[ 0 ] = this.flaggedSamples;
			return h;

		}

		for ( const e of this.entries ) h[ e >>> 16 ] ++;
		return h;

	}

}
