import { chromium } from 'playwright-core';
import fs from 'node:fs';
import { startServer } from '../../scripts/serve.mjs';

/** Debian's chromium (or $CHROMIUM), as CI installs it: playwright cannot download its own here. */
export function chromiumPath() {

	const candidates = [ process.env.CHROMIUM, '/usr/bin/chromium', '/usr/bin/chromium-browser' ].filter( Boolean );
	return candidates.find( ( p ) => fs.existsSync( p ) ) ?? null;

}

/**
 * Headless Chromium with WebGL2 on SwiftShader (current Chromium needs
 * --enable-unsafe-swiftshader for it), a loopback server over web/ with `mounts`, and the
 * harness page loaded. Network features that would try to reach the internet are off.
 */
export async function openHarness( mounts ) {

	const server = await startServer( { mounts } );
	const browser = await chromium.launch( {
		executablePath: chromiumPath(),
		headless: true,
		args: [ '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist', '--no-sandbox', '--disable-background-networking', '--disable-component-update', '--disable-sync', '--no-first-run', '--disable-quic' ],
	} );
	const page = await browser.newPage();
	const errors = [];
	page.on( 'pageerror', ( e ) => errors.push( String( e ) ) );
	page.on( 'console', ( m ) => {

		if ( m.type() === 'error' ) errors.push( m.text() );

	} );
	await page.goto( `${server.url}/test/render.html` );
	await page.waitForFunction( () => window.harnessReady === true );
	return {
		page, errors, url: server.url,
		render: ( options ) => page.evaluate( ( o ) => window.renderViews( o ), options ),
		close: async () => {

			await browser.close();
			await server.close();

		},
	};

}
