/** A GLB file's JSON and binary chunks, and its accessors as typed arrays (for tests without three.js). */
export function parseGlb( bytes ) {

	const data = new DataView( bytes.buffer, bytes.byteOffset, bytes.byteLength );
	if ( data.getUint32( 0, true ) !== 0x46546c67 ) throw new Error( 'not a GLB' );
	const jsonLength = data.getUint32( 12, true );
	const json = JSON.parse( new TextDecoder().decode( bytes.subarray( 20, 20 + jsonLength ) ) );
	const binStart = 20 + jsonLength + 8;
	const bin = bytes.subarray( binStart, binStart + data.getUint32( 20 + jsonLength, true ) );
	const view = ( index ) => {

		const v = json.bufferViews[ index ];
		const out = new ArrayBuffer( v.byteLength );
		new Uint8Array( out ).set( bin.subarray( v.byteOffset ?? 0, ( v.byteOffset ?? 0 ) + v.byteLength ) );
		return out;

	};

	const accessor = ( index ) => {

		const a = json.accessors[ index ];
		const size = { SCALAR: 1, VEC3: 3, VEC4: 4 }[ a.type ];
		const Type = { 5126: Float32Array, 5125: Uint32Array }[ a.componentType ];
		return new Type( view( a.bufferView ), a.byteOffset ?? 0, a.count * size );

	};

	return { json, bin, view, accessor };

}

/** The MIRRORBAKE_self_reflection table's inputs in a GLB: the extension, its views, the mesh's accessors. */
export function tableInputs( glb, name = 'MIRRORBAKE_self_reflection' ) {

	const primitive = glb.json.meshes[ 0 ].primitives[ 0 ];
	const ext = primitive.extensions[ name ];
	const views = {};
	for ( const key of [ 'mask', 'wordOffsets', 'entries' ] ) if ( Number.isInteger( ext[ key ] ) ) views[ key ] = glb.view( ext[ key ] );
	if ( ext.directionMasks ) {

		views.directionMasks = {};
		for ( const key of [ 'index', 'words' ] ) if ( Number.isInteger( ext.directionMasks[ key ] ) ) views.directionMasks[ key ] = glb.view( ext.directionMasks[ key ] );

	}

	const mesh = {
		position: glb.accessor( primitive.attributes.POSITION ),
		normal: glb.accessor( primitive.attributes.NORMAL ),
		tangent: glb.accessor( primitive.attributes.TANGENT ),
		index: glb.accessor( primitive.indices ),
	};
	return { ext, views, mesh };

}

/** A GLB of `json` and the binary chunk `bin` (what parseGlb reads back); the JSON padded with spaces. */
export function writeGlb( json, bin ) {

	let text = JSON.stringify( json );
	while ( text.length % 4 ) text += ' ';
	const header = Buffer.alloc( 20 );
	header.writeUInt32LE( 0x46546c67, 0 );
	header.writeUInt32LE( 2, 4 );
	header.writeUInt32LE( text.length, 12 );
	header.write( 'JSON', 16, 'ascii' );
	const binHeader = Buffer.alloc( 8 );
	binHeader.writeUInt32LE( bin.length, 0 );
	binHeader.write( 'BIN\0', 4, 'latin1' );
	const out = Buffer.concat( [ header, Buffer.from( text ), binHeader, bin ] );
	out.writeUInt32LE( out.length, 8 );
	return out;

}
