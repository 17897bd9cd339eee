// An independent reader of our glTF files: three.js's GLTFLoader, run by Node.js.
// Usage: node gltf_three.mjs NODE_MODULES FILE FRAME...
// Prints the JSON of worldPositions (gltf_three_eval.mjs) for FILE at the key of each FRAME.
import { readFileSync } from "node:fs";
import { join } from "node:path";
import { pathToFileURL } from "node:url";
import { worldPositions } from "./gltf_three_eval.mjs";

const [modules, file, ...frames] = process.argv.slice(2);
const THREE = await import(pathToFileURL(join(modules, "three/build/three.module.js")).href);
const { GLTFLoader } = await import(pathToFileURL(join(modules, "three/examples/jsm/loaders/GLTFLoader.js")).href);

const bytes = readFileSync(file);
const data = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
console.log(JSON.stringify(await worldPositions(THREE, GLTFLoader, data, frames)));
