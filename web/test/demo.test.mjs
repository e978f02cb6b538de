// The demo page as a user meets it: it loads the exported teapot under `city` with no console
// error, switches modes and environments from its panel's state, shows the traced share in
// hybrid, and takes a dropped .glb and a dropped .exr.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { chromium } from 'playwright-core';
import { mirrorbake, REPO_ROOT, WEB_ROOT } from './helpers/cli.mjs';
import { chromiumPath } from './helpers/browser.mjs';
import { startServer } from '../scripts/serve.mjs';

const skip = chromiumPath() ? false : 'no chromium (apt-get install chromium)';
const ASSETS = path.join( WEB_ROOT, 'test/out/demo-assets' );
let server, browser;

before( async () => {

	if ( skip ) return;
	// The demo's assets, as `npm run demo` prepares them, in a folder of the test's own
	fs.mkdirSync( ASSETS, { recursive: true } );
	mirrorbake( 'export', 'teapot', '-o', path.join( ASSETS, 'teapot.glb' ) );
	mirrorbake( 'export', 'sphere', '-o', path.join( ASSETS, 'sphere.glb' ) );
	for ( const env of [ 'city', 'studio' ] ) fs.copyFileSync( path.join( REPO_ROOT, 'crates/mirrorbake-assets/data/env', `${env}.exr` ), path.join( ASSETS, `${env}.exr` ) );
	server = await startServer( { mounts: { 'demo/assets': ASSETS } } );
	browser = await chromium.launch( { executablePath: chromiumPath(), headless: true, args: [ '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist', '--no-sandbox', '--disable-background-networking', '--disable-component-update', '--no-first-run' ] } );

} );
after( async () => {

	await browser?.close();
	await server?.close();

} );

test( 'the demo loads, switches modes and environments, and takes dropped files', { skip, timeout: 300_000 }, async () => {

	const page = await browser.newPage( { viewport: { width: 480, height: 320 } } );
	const errors = [];
	page.on( 'pageerror', ( e ) => errors.push( String( e ) ) );
	page.on( 'console', ( m ) => m.type() === 'error' && errors.push( m.text() ) );
	await page.goto( `${server.url}/demo/?mode=hybrid&split` );
	await page.waitForFunction( () => /traced share/.test( document.getElementById( 'hud' ).textContent ), null, { timeout: 120_000 } );
	const hud = () => page.evaluate( () => document.getElementById( 'hud' ).textContent );
	assert.match( await hud(), /teapot: 1 baked mesh/ );
	// Exported without --masks: hybrid says it uses the table's flag
	assert.match( await hud(), /traced share [\d.]+ % of the object's pixels \(table flag/ );
	assert.match( await hud(), /load to first frame \d+ ms/ );
	assert.match( await hud(), /ms\/frame/ );

	// Every mode from the panel's state
	for ( const mode of [ 'envmap', 'table-vertex', 'table-pixel', 'raytrace' ] ) {

		await page.evaluate( ( m ) => {

			window.mirrorbakeDemo.state.mode = m;
			for ( const x of window.mirrorbakeDemo.materials() ) x.mode = m;

		}, mode );
		await page.waitForFunction( ( m ) => document.getElementById( 'hud' ).textContent.startsWith( m ), mode, { timeout: 60_000 } );

	}

	// Drop a GLB and an environment, as a user drags them onto the page
	const drop = ( file, type ) => page.evaluate( async ( [ url, name, mime ] ) => {

		const bytes = await ( await fetch( url ) ).arrayBuffer();
		const transfer = new DataTransfer();
		transfer.items.add( new File( [ bytes ], name, { type: mime } ) );
		window.dispatchEvent( new DragEvent( 'drop', { dataTransfer: transfer, cancelable: true } ) );

	}, [ `/demo/assets/${file}`, file, type ] );
	await drop( 'sphere.glb', 'model/gltf-binary' );
	await page.waitForFunction( () => /sphere\.glb: 1 baked mesh/.test( document.getElementById( 'hud' ).textContent ), null, { timeout: 60_000 } );
	await drop( 'studio.exr', 'image/x-exr' );
	await page.waitForFunction( () => /environment studio\.exr/.test( document.getElementById( 'hud' ).textContent ), null, { timeout: 60_000 } );
	assert.deepEqual( errors, [] );

} );
