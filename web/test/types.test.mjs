// The package's types (src/index.d.ts) compile against @types/three, with the README's usage
// (test/types-usage.ts), and name every export of src/index.js.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { WEB_ROOT } from '../scripts/serve.mjs';

test( 'tsc --noEmit accepts the typed usage', () => {

	execFileSync( process.execPath, [ path.join( WEB_ROOT, 'node_modules/typescript/bin/tsc' ), '-p', path.join( WEB_ROOT, 'tsconfig.json' ) ], { stdio: 'pipe' } );

} );

test( 'every runtime export is declared', async () => {

	const runtime = Object.keys( await import( '../src/index.js' ) ).sort();
	const declared = fs.readFileSync( path.join( WEB_ROOT, 'src/index.d.ts' ), 'utf8' );
	const missing = runtime.filter( ( name ) => ! new RegExp( `export (declare )?(class|function|const|type|interface) ${name}\\b` ).test( declared ) );
	assert.deepEqual( missing, [] );

} );
