/**
 * `npm run demo`: exports the teapot (and the bunny, when ../shared has it) with the mirrorbake
 * CLI into demo/assets/, copies the built-in environments beside them, and serves web/ on
 * http://127.0.0.1:8765/demo/. Options: --port N, --rebuild (export again).
 */
import fs from 'node:fs';
import path from 'node:path';
import { execFileSync } from 'node:child_process';
import { startServer, WEB_ROOT } from './serve.mjs';

const args = process.argv.slice( 2 );
const port = Number( args[ args.indexOf( '--port' ) + 1 ] ) || 8765;
const rebuild = args.includes( '--rebuild' );
const repo = path.resolve( WEB_ROOT, '..' );
const assets = path.join( WEB_ROOT, 'demo/assets' );
fs.mkdirSync( assets, { recursive: true } );

function mirrorbake( ...cli ) {

	const built = [ 'release', 'debug' ].map( ( p ) => path.join( repo, 'target', p, 'mirrorbake' ) ).find( ( p ) => fs.existsSync( p ) );
	const [ cmd, argv ] = built ? [ built, cli ] : [ 'cargo', [ 'run', '--release', '-q', '--', ...cli ] ];
	execFileSync( cmd, argv, { cwd: repo, stdio: 'inherit' } );

}

const meshes = { teapot: 'teapot', bunny: path.resolve( repo, '../shared/assets/mesh/bunny.obj' ) };
for ( const [ name, mesh ] of Object.entries( meshes ) ) {

	const out = path.join( assets, `${name}.glb` );
	if ( mesh !== 'teapot' && ! fs.existsSync( mesh ) ) continue;
	// With hybrid's direction masks: the demo's hybrid is then exact
	if ( rebuild || ! fs.existsSync( out ) ) mirrorbake( 'export', mesh, '--masks', '-o', out );

}

for ( const env of [ 'city', 'studio' ] ) fs.copyFileSync( path.join( repo, 'crates/mirrorbake-assets/data/env', `${env}.exr` ), path.join( assets, `${env}.exr` ) );
const { url } = await startServer( { port } );
console.log( `mirrorbake demo: ${url}/demo/  (Ctrl-C stops)` );
