/**
 * mirrorbake-three: mirror objects with their self-reflections in three.js, from tables baked
 * by mirrorbake (`mirrorbake export MESH -o OBJECT.glb`) and carried in glTF by the
 * MIRRORBAKE_self_reflection extension.
 */
export { GLTFMirrorBakeExtension } from './GLTFMirrorBakeExtension.js';
export { MirrorBakeMaterial, MODES, envRotationInverse } from './MirrorBakeMaterial.js';
export { MirrorBakeMesh, applyMirrorBake } from './MirrorBakeMesh.js';
export { MirrorBakeBackground } from './MirrorBakeBackground.js';
export { METALS, resolveMetal, fresnelConductor } from './MirrorBakeMetals.js';
export { createMirrorBakeGeometry } from './MirrorBakeGeometry.js';
export { MirrorBakeTable, MirrorBakeError, EXTENSION_NAME, EXTENSION_VERSION, TRAPPED, crc32 } from './MirrorBakeTable.js';
