import zlib from 'node:zlib';
import { crc32 } from '../../src/MirrorBakeTable.js';

/** An 8-bit RGB PNG of `rgba` (width × height × 4, top row first), alpha dropped. */
export function encodePng( width, height, rgba ) {

	const raw = Buffer.alloc( height * ( 1 + 3 * width ) );
	for ( let y = 0; y < height; y ++ ) {

		const row = y * ( 1 + 3 * width );
		for ( let x = 0; x < width; x ++ ) for ( let c = 0; c < 3; c ++ ) raw[ row + 1 + 3 * x + c ] = rgba[ 4 * ( y * width + x ) + c ];

	}

	const chunk = ( type, body ) => {

		const out = Buffer.alloc( 12 + body.length );
		out.writeUInt32BE( body.length, 0 );
		out.write( type, 4, 'ascii' );
		body.copy( out, 8 );
		out.writeUInt32BE( crc32( [ out.subarray( 4, 8 + body.length ) ] ), 8 + body.length );
		return out;

	};

	const header = Buffer.alloc( 13 );
	header.writeUInt32BE( width, 0 );
	header.writeUInt32BE( height, 4 );
	header.set( [ 8, 2, 0, 0, 0 ], 8 );
	return Buffer.concat( [ Buffer.from( [ 0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a ] ), chunk( 'IHDR', header ), chunk( 'IDAT', zlib.deflateSync( raw ) ), chunk( 'IEND', Buffer.alloc( 0 ) ) ] );

}
