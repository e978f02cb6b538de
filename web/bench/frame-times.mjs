/**
 * `npm run bench`: the web path's figures, measured in one run on this machine.
 * - bytes: the exported GLB (with hybrid's direction masks), its table (masks included) and
 *   mesh parts, gzip -9 of it (what a server sends), and the compact .mbt table of the same bake;
 * - headless Chromium (WebGL2 on SwiftShader, so only ratios mean anything): load to first
 *   frame, and the median frame time per mode over FRAMES frames at 512 × 512 (the modes in
 *   turn, frame after frame, so that the machine's load falls on all alike), as a ratio to envmap;
 *   hybrid twice, with the direction masks and with the table's flag.
 * MODES=envmap,table-pixel (say) times those modes only (envmap is always among them, the ratios'
 * base): on SwiftShader hybrid and raytrace take seconds a frame.
 * Writes bench/out/frame-times.json and prints a table.
 */
import fs from 'node:fs';
import path from 'node:path';
import zlib from 'node:zlib';
import { mirrorbake, REPO_ROOT, SHARED, WEB_ROOT } from '../test/helpers/cli.mjs';
import { openHarness } from '../test/helpers/browser.mjs';

const FRAMES = Number( process.env.FRAMES ?? 15 );
const OUT = path.join( WEB_ROOT, 'bench/out' );
fs.mkdirSync( OUT, { recursive: true } );
const scenes = [ { name: 'teapot', mesh: 'teapot', camera: { origin: [ 2.6, 1.6, 4.2 ], target: [ 0, 0, 0 ], up: [ 0, 1, 0 ], fov: 35 } } ];
const bunny = path.join( SHARED, 'assets/mesh/bunny.obj' );
if ( fs.existsSync( bunny ) ) scenes.push( { name: 'bunny', mesh: bunny, camera: { origin: [ 0, 0.6, 4.5 ], target: [ 0, 0, 0 ], up: [ 0, 1, 0 ], fov: 35 } } );
const ALL_MODES = [ 'envmap', 'table-vertex', 'table-pixel', 'hybrid', { mode: 'hybrid', hybridFlag: 'table' }, 'raytrace' ];
const wanted = process.env.MODES?.split( ',' ).map( ( m ) => m.trim() );
const MODES = wanted ? ALL_MODES.filter( ( m ) => m === 'envmap' || wanted.includes( typeof m === 'string' ? m : 'hybrid-table-flag' ) ) : ALL_MODES;
const median = ( xs ) => [ ...xs ].sort( ( a, b ) => a - b )[ Math.floor( xs.length / 2 ) ];

const harness = await openHarness( { out: OUT, env: path.join( REPO_ROOT, 'crates/mirrorbake-assets/data/env' ) } );
const report = [];
for ( const scene of scenes ) {

	const glb = path.join( OUT, `${scene.name}.glb` );
	// One bake with the masks: the .mbt, and the GLB from it
	mirrorbake( 'bake', scene.mesh, '--masks', '-o', path.join( OUT, `${scene.name}.mbt` ) );
	const printed = mirrorbake( 'export', scene.mesh, '--table', path.join( OUT, `${scene.name}.mbt` ), '-o', glb );
	const [ , total, table, mesh ] = printed.match( /bytes\s+(\d+) in all: table (\d+), mesh and JSON (\d+)/ ).map( Number );
	const bytes = { glb: total, table, mesh, glbGzip: zlib.gzipSync( fs.readFileSync( glb ), { level: 9 } ).length, compactMbt: fs.statSync( path.join( OUT, `${scene.name}.mbt` ) ).size };
	const run = await harness.render( { glb: `/out/${scene.name}.glb`, env: '/env/city.exr', modes: MODES, camera: scene.camera, width: 512, height: 512, frames: FRAMES } );
	const modes = {};
	for ( const r of run.results ) modes[ r.mode === 'hybrid' && r.hybridFlag === 'table' ? 'hybrid (table flag)' : r.mode ] = { medianMs: median( r.frameMs ), tracedShare: r.traced?.share };
	for ( const m of Object.values( modes ) ) m.ratioToEnvmap = m.medianMs / modes.envmap.medianMs;
	report.push( { scene: scene.name, bytes, loadToFirstFrameMs: run.loadMs + run.results[ 0 ].firstFrameMs, modes } );

}

await harness.close();
fs.writeFileSync( path.join( OUT, 'frame-times.json' ), JSON.stringify( report, null, 1 ) );
for ( const r of report ) {

	const b = r.bytes;
	console.log( `\n${r.scene}: GLB ${b.glb} bytes (table ${b.table}, mesh + JSON ${b.mesh}; gzip -9 ${b.glbGzip}); compact .mbt ${b.compactMbt}; load to first frame ${r.loadToFirstFrameMs.toFixed( 0 )} ms` );
	console.log( '| mode | median ms | × envmap | traced share |\n| --- | ---: | ---: | ---: |' );
	for ( const [ mode, m ] of Object.entries( r.modes ) ) console.log( `| ${mode} | ${m.medianMs.toFixed( 1 )} | ${m.ratioToEnvmap.toFixed( 2 )} | ${m.tracedShare === undefined || m.tracedShare === null ? '' : ( 100 * m.tracedShare ).toFixed( 1 ) + ' %'} |` );

}
