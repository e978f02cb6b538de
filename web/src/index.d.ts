// Types of mirrorbake-three, the three.js addon for tables baked by mirrorbake.
import { BufferGeometry, Camera, Mesh, ShaderMaterial, Texture, WebGLRenderer, Object3D, Matrix3 } from 'three';
import { GLTFLoaderPlugin, GLTFParser, GLTF } from 'three/examples/jsm/loaders/GLTFLoader.js';

/** The glTF extension's name: `MIRRORBAKE_self_reflection`. */
export const EXTENSION_NAME: 'MIRRORBAKE_self_reflection';
/** The extension version this reader accepts. */
export const EXTENSION_VERSION: 1;
/** k of a sample still on the object after K reflections (rendered black). */
export const TRAPPED: 0;

/** The rendering modes. */
export type MirrorBakeMode = 'envmap' | 'table-vertex' | 'table-pixel' | 'hybrid' | 'raytrace';
/** What decides which of hybrid's fragments are ray traced. */
export type MirrorBakeHybridFlag = 'conservative' | 'table';
export const MODES: readonly MirrorBakeMode[];

/** Why a baked table could not be used; the object then renders as envmap. */
export class MirrorBakeError extends Error {
	name: 'MirrorBakeError';
}

/** IEEE CRC-32 over the bytes of the given chunks, in order. */
export function crc32( chunks: Iterable<ArrayBufferView> ): number;

/** The extension's buffer views. */
export interface MirrorBakeTableViews {
	mask: ArrayBuffer;
	wordOffsets?: ArrayBuffer;
	entries?: ArrayBuffer;
	/** The views `directionMasks.index` and `.words` name, when the extension has them. */
	directionMasks?: { index?: ArrayBuffer; words?: ArrayBuffer };
}

/**
 * hybrid's direction masks: per triangle side, the 16 × 16 cells of directions in which a mirror
 * ray leaving it may hit the object again (pooled: entry 0 the empty mask, 1 the full one).
 */
export interface MirrorBakeDirectionMasks {
	/** Pool entry of triangle t's side: `index[ 2 t + side ]`, side 0 the front of its winding. */
	index: Uint32Array;
	/** 8 words per entry: cell `c = j · 16 + i` of entry e is bit `c % 32` of `words[ 8 e + c / 32 ]`. */
	words: Uint32Array;
	/** Masks in the pool, the empty and the full one included. */
	entries: number;
}

/** The primitive's accessors the table was baked for (checked against meshCrc32). */
export interface MirrorBakeMeshArrays {
	position: Float32Array;
	normal: Float32Array;
	tangent: Float32Array;
	index: Uint32Array;
}

/** A baked self-reflection table in the extension's texture layout, checked on construction. */
export class MirrorBakeTable {
	/** @throws {MirrorBakeError} naming the field that does not add up. */
	constructor( ext: object, views: MirrorBakeTableViews, mesh: MirrorBakeMeshArrays );
	readonly flagOnly: boolean;
	readonly vertexCount: number;
	readonly sampleAzimuths: number;
	readonly sampleRings: number;
	/** S: azimuths × rings + 1. */
	readonly sampleCount: number;
	readonly exitAzimuths: number;
	readonly exitRings: number;
	/** D: azimuths × rings + 2. */
	readonly exitCount: number;
	/** K. */
	readonly maxBounces: number;
	/** Secondary-ray offset as a fraction of the bounding-box diagonal. */
	readonly offsetScale: number;
	readonly wordsPerVertex: number;
	readonly flaggedSamples: number;
	readonly meshFingerprint: string;
	readonly mask: Uint32Array;
	readonly wordOffsets: Uint32Array;
	readonly entries: Uint32Array;
	/** 1 where any sample of the vertex has k ≠ 1. */
	readonly vertexSelfReflects: Uint8Array;
	/** hybrid's direction masks, or null when the file carries none. */
	readonly directionMasks: MirrorBakeDirectionMasks | null;
	/** k (0 = trapped) and exit index of sample `s` of vertex `v`. */
	sample( v: number, s: number ): { k: number; exit: number };
	/** Entry 0: trapped samples; entry k: samples with k reflections. */
	kHistogram(): number[];
}

export interface MirrorBakeMaterialParameters {
	/** Equirectangular environment (linear RGB), in mirrorbake's convention. */
	envMap?: Texture | null;
	/** Default `table-pixel` with a full table, else `envmap`. */
	mode?: MirrorBakeMode;
	/** Stops: the output is radiance × 2^exposure. Default 0. */
	exposure?: number;
	/** Degrees about +Y. Default 0. */
	envRotation?: number;
	/** The object's material: null (the perfect mirror, the default), a preset name or a conductor. */
	metal?: MirrorBakeMetalName | MirrorBakeMetal | null;
	/** hybrid: `conservative` (the default: the direction masks where the file has them, else the table's flag) or `table`. */
	hybridFlag?: MirrorBakeHybridFlag;
}

/** A conductor: the complex index of refraction η + i·k per R, G, B channel. */
export interface MirrorBakeMetal {
	eta: [number, number, number];
	k: [number, number, number];
}

/** The presets of `mirrorbake render --metal`. */
export type MirrorBakeMetalName = 'mirror' | 'gold' | 'copper' | 'silver' | 'aluminium' | 'chrome';

/** The presets: η and k per RGB (null for the mirror). */
export const METALS: Readonly<Record<MirrorBakeMetalName, MirrorBakeMetal | null>>;
/** A preset name or `{ eta, k }` checked (finite, ≥ 0) into `{ eta, k }`, or null for the mirror; throws with the reason. */
export function resolveMetal( metal: MirrorBakeMetalName | string | MirrorBakeMetal | null | undefined ): MirrorBakeMetal | null;
/** The unpolarised conductor Fresnel reflectance of one channel at cos θ = c. */
export function fresnelConductor( c: number, eta: number, k: number ): number;

/** Every mode of mirrorbake as a three.js material (WebGL2). */
export class MirrorBakeMaterial extends ShaderMaterial {
	constructor( parameters: MirrorBakeMaterialParameters & { geometry: BufferGeometry; table?: MirrorBakeTable | null; tableError?: Error | null } );
	readonly isMirrorBakeMaterial: true;
	readonly table: MirrorBakeTable | null;
	readonly sourceGeometry: BufferGeometry;
	/** The requested mode. */
	mode: MirrorBakeMode;
	/** What renders: the requested mode, or envmap when it cannot be served. */
	readonly effectiveMode: MirrorBakeMode;
	/** Why the requested mode fell back to envmap, or null. */
	readonly fallbackReason: string | null;
	/** hybrid: `conservative` (direction masks, where the table has them) or `table` (the table's flag). */
	hybridFlag: MirrorBakeHybridFlag;
	/** The flag hybrid uses: `conservative` only where the table has direction masks; null without a table. */
	readonly effectiveHybridFlag: MirrorBakeHybridFlag | null;
	/** table-pixel and table-vertex: skip the lookup where a corner's cell is surely all k = 1 (default true; the same image). */
	lookupShortcuts: boolean;
	envMap: Texture | null;
	exposure: number;
	envRotation: number;
	/** The object's material: set a preset name or `{ eta, k }`; reads back `{ eta, k }`, or null for the mirror. Changes live. */
	get metal(): MirrorBakeMetal | null;
	set metal( metal: MirrorBakeMetalName | string | MirrorBakeMetal | null );
	/** Clamp and sRGB-encode (an 8-bit canvas, the default) or write linear radiance. */
	outputSRGB: boolean;
	/** K: the table's, else 8. */
	readonly maxBounces: number;
	/** The share of `object`'s pixels that hybrid traces from `camera`, counted at width × height. */
	measureTracedShare( renderer: WebGLRenderer, object: Object3D, camera: Camera, width?: number, height?: number ): { objectPixels: number; tracedPixels: number; share: number };
}

/** World directions → the environment map's frame for a rotation of `degrees` about +Y. */
export function envRotationInverse( degrees: number, target?: Matrix3 ): Matrix3;

/** A mirror object: `geometry` (indexed, with NORMAL and TANGENT) drawn with a MirrorBakeMaterial. */
export class MirrorBakeMesh extends Mesh<BufferGeometry, MirrorBakeMaterial> {
	constructor( geometry: BufferGeometry, table: MirrorBakeTable | null, parameters?: MirrorBakeMaterialParameters );
	readonly isMirrorBakeMesh: true;
}

/** Turns `mesh` into a mirror object in place; returns its new material. */
export function applyMirrorBake( mesh: Mesh, table: MirrorBakeTable | null, parameters?: MirrorBakeMaterialParameters & { tableError?: Error | null } ): MirrorBakeMaterial;

/** The geometry a MirrorBakeMaterial draws: triangles unshared, with corner indices and barycentrics. */
export function createMirrorBakeGeometry( geometry: BufferGeometry ): BufferGeometry;

/** The environment behind everything, in mirrorbake's equirectangular convention. */
export class MirrorBakeBackground extends Mesh {
	constructor( parameters?: { envMap?: Texture | null; exposure?: number; envRotation?: number } );
	readonly isMirrorBakeBackground: true;
	envMap: Texture | null;
	exposure: number;
	envRotation: number;
	outputSRGB: boolean;
}

/** GLTFLoader plugin: primitives with MIRRORBAKE_self_reflection become mirror objects. */
export class GLTFMirrorBakeExtension implements GLTFLoaderPlugin {
	constructor( parser: GLTFParser, options?: MirrorBakeMaterialParameters );
	readonly name: 'MIRRORBAKE_self_reflection';
	readonly parser: GLTFParser;
	/** Why each unusable table was refused, in file order (the first is also logged once). */
	readonly errors: MirrorBakeError[];
	afterRoot( result: GLTF ): Promise<void>;
}
