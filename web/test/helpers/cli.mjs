import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { WEB_ROOT } from '../../scripts/serve.mjs';

export { WEB_ROOT };

export const REPO_ROOT = path.resolve( WEB_ROOT, '..' );
/** ../shared beside the checkout (reference renders, the bunny); absent on some machines. */
export const SHARED = process.env.MIRRORBAKE_SHARED ?? path.resolve( REPO_ROOT, '..', 'shared' );

/** The mirrorbake binary: $MIRRORBAKE_BIN, else the workspace's debug or release build. */
export function mirrorbakeBin() {

	const candidates = [ process.env.MIRRORBAKE_BIN, path.join( REPO_ROOT, 'target/debug/mirrorbake' ), path.join( REPO_ROOT, 'target/release/mirrorbake' ) ].filter( Boolean );
	const found = candidates.find( ( p ) => fs.existsSync( p ) );
	if ( ! found ) throw new Error( `no mirrorbake binary (tried ${candidates.join( ', ' )}): run \`cargo build -p mirrorbake-cli\` first` );
	return found;

}

/** Runs the CLI; returns stdout. Throws with its stderr on a non-zero exit. */
export function mirrorbake( ...args ) {

	return execFileSync( mirrorbakeBin(), args.map( String ), { encoding: 'utf8', stdio: [ 'ignore', 'pipe', 'pipe' ] } );

}

/** Runs the CLI expecting failure; returns { status, stderr }. */
export function mirrorbakeFails( ...args ) {

	try {

		execFileSync( mirrorbakeBin(), args.map( String ), { encoding: 'utf8', stdio: [ 'ignore', 'pipe', 'pipe' ] } );

	} catch ( error ) {

		return { status: error.status, stderr: String( error.stderr ) };

	}

	throw new Error( `mirrorbake ${args.join( ' ' )} succeeded, but should have failed` );

}
