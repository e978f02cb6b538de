import { BufferAttribute, BufferGeometry } from 'three';

/**
 * The geometry a MirrorBakeMaterial draws: `geometry`'s triangles unshared (three vertices each)
 * so that every fragment knows its triangle's three source vertex indices (`mbCorners`), its
 * barycentrics (`mbBary`, one-hot per corner, interpolated) and the triangle's geometric normal
 * by its winding (`mbFaceNormal`) and its index in `geometry` (`mbTriangle`: hybrid's direction
 * masks are per triangle). WebGL2 has neither gl_PrimitiveID nor barycentrics, and the tables are
 * looked up per source vertex. Vertex and triangle indices travel as floats: exact below 2^24.
 *
 * @param {BufferGeometry} geometry indexed (or not) with position and normal
 * @returns {BufferGeometry}
 */
export function createMirrorBakeGeometry( geometry ) {

	const position = geometry.attributes.position;
	const normal = geometry.attributes.normal;
	if ( position.count >= 2 ** 24 ) throw new Error( `createMirrorBakeGeometry: ${position.count} vertices; at most 2^24 are supported` );
	const index = geometry.index;
	const triangles = Math.floor( ( index ? index.count : position.count ) / 3 );
	if ( triangles >= 2 ** 24 ) throw new Error( `createMirrorBakeGeometry: ${triangles} triangles; at most 2^24 are supported` );
	const corner = ( t, c ) => index ? index.getX( 3 * t + c ) : 3 * t + c;
	const out = { position: new Float32Array( 9 * triangles ), normal: new Float32Array( 9 * triangles ), mbCorners: new Float32Array( 9 * triangles ), mbBary: new Float32Array( 9 * triangles ), mbFaceNormal: new Float32Array( 9 * triangles ), mbTriangle: new Float32Array( 3 * triangles ) };
	const p = [ [ 0, 0, 0 ], [ 0, 0, 0 ], [ 0, 0, 0 ] ];
	for ( let t = 0; t < triangles; t ++ ) {

		const ids = [ corner( t, 0 ), corner( t, 1 ), corner( t, 2 ) ];
		for ( let c = 0; c < 3; c ++ ) {

			p[ c ][ 0 ] = position.getX( ids[ c ] );
			p[ c ][ 1 ] = position.getY( ids[ c ] );
			p[ c ][ 2 ] = position.getZ( ids[ c ] );

		}

		// (p1 − p0) × (p2 − p0), normalised (Mesh::face_normal)
		const e1 = [ p[ 1 ][ 0 ] - p[ 0 ][ 0 ], p[ 1 ][ 1 ] - p[ 0 ][ 1 ], p[ 1 ][ 2 ] - p[ 0 ][ 2 ] ];
		const e2 = [ p[ 2 ][ 0 ] - p[ 0 ][ 0 ], p[ 2 ][ 1 ] - p[ 0 ][ 1 ], p[ 2 ][ 2 ] - p[ 0 ][ 2 ] ];
		const ng = [ e1[ 1 ] * e2[ 2 ] - e1[ 2 ] * e2[ 1 ], e1[ 2 ] * e2[ 0 ] - e1[ 0 ] * e2[ 2 ], e1[ 0 ] * e2[ 1 ] - e1[ 1 ] * e2[ 0 ] ];
		const len = Math.hypot( ng[ 0 ], ng[ 1 ], ng[ 2 ] ) || 1;
		for ( let c = 0; c < 3; c ++ ) {

			const o = 9 * t + 3 * c;
			for ( let a = 0; a < 3; a ++ ) {

				out.position[ o + a ] = p[ c ][ a ];
				out.mbCorners[ o + a ] = ids[ a ];
				out.mbBary[ o + a ] = a === c ? 1 : 0;
				out.mbFaceNormal[ o + a ] = ng[ a ] / len;

			}

			out.normal[ o ] = normal.getX( ids[ c ] );
			out.normal[ o + 1 ] = normal.getY( ids[ c ] );
			out.normal[ o + 2 ] = normal.getZ( ids[ c ] );
			out.mbTriangle[ 3 * t + c ] = t;

		}

	}

	const expanded = new BufferGeometry();
	for ( const [ name, array ] of Object.entries( out ) ) expanded.setAttribute( name, new BufferAttribute( array, name === 'mbTriangle' ? 1 : 3 ) );
	expanded.computeBoundingSphere();
	expanded.computeBoundingBox();
	return expanded;

}
