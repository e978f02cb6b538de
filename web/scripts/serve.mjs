/**
 * A static file server for the demo page and the browser tests, on loopback only. Written here
 * (about 50 lines on node:http) rather than taken from npm because all it needs is GET of files
 * under a few roots with the right MIME types, and the tests need it in-process on a free port.
 *
 * Run directly: `node scripts/serve.mjs [PORT]` serves web/ (the demo is at /demo/).
 */
import http from 'node:http';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

export const WEB_ROOT = path.resolve( path.dirname( fileURLToPath( import.meta.url ) ), '..' );

const MIME = {
	'.html': 'text/html; charset=utf-8', '.js': 'text/javascript; charset=utf-8', '.mjs': 'text/javascript; charset=utf-8',
	'.json': 'application/json', '.css': 'text/css', '.glb': 'model/gltf-binary', '.gltf': 'model/gltf+json',
	'.exr': 'image/x-exr', '.hdr': 'image/vnd.radiance', '.png': 'image/png', '.map': 'application/json', '.wasm': 'application/wasm',
};

/**
 * Serves `root` at `/` and each `mounts[prefix]` folder at `/prefix/`, on 127.0.0.1.
 * @returns {Promise<{url: string, close: () => Promise<void>}>}
 */
export function startServer( { root = WEB_ROOT, port = 0, mounts = {} } = {} ) {

	const server = http.createServer( ( req, res ) => {

		const url = new URL( req.url, 'http://localhost' );
		let pathname = decodeURIComponent( url.pathname );
		let base = root;
		for ( const [ prefix, dir ] of Object.entries( mounts ) ) {

			if ( pathname.startsWith( `/${prefix}/` ) ) {

				base = dir;
				pathname = pathname.slice( prefix.length + 1 );

			}

		}

		if ( pathname.endsWith( '/' ) ) pathname += 'index.html';
		const file = path.join( base, pathname );
		if ( ! file.startsWith( path.resolve( base ) ) || req.method !== 'GET' ) {

			res.writeHead( 403 ).end();
			return;

		}

		fs.readFile( file, ( error, data ) => {

			if ( error ) {

				res.writeHead( 404, { 'content-type': 'text/plain' } ).end( `not found: ${pathname}` );
				return;

			}

			res.writeHead( 200, { 'content-type': MIME[ path.extname( file ) ] ?? 'application/octet-stream', 'cache-control': 'no-store' } ).end( data );

		} );

	} );
	return new Promise( ( resolve, reject ) => {

		server.on( 'error', reject );
		server.listen( port, '127.0.0.1', () => resolve( {
			url: `http://127.0.0.1:${server.address().port}`,
			close: () => new Promise( ( done ) => server.close( () => done() ) ),
		} ) );

	} );

}

if ( process.argv[ 1 ] === fileURLToPath( import.meta.url ) ) {

	const { url } = await startServer( { port: Number( process.argv[ 2 ] ?? 8765 ) } );
	console.log( `serving ${WEB_ROOT} at ${url}/ (demo: ${url}/demo/); Ctrl-C stops` );

}
