// Decodes a binary geometry frame (docs/editor.md, "The geometry frame"):
//   "PCGF"  u32 header_length  header (JSON, space padded)  array data (little-endian)

const MAGIC = 0x46474350; // "PCGF" read as a little-endian u32
const TYPES = { f32: Float32Array, u32: Uint32Array, u16: Uint16Array };
const LITTLE_ENDIAN = new Uint8Array(new Uint32Array([1]).buffer)[0] === 1;

export class FrameError extends Error {}

/** Returns {header, arrays: {name: TypedArray}}; the arrays are views into `buffer` (copy to keep). */
export function decodeFrame(buffer) {
  if (!(buffer instanceof ArrayBuffer) || buffer.byteLength < 8) throw new FrameError("frame too short");
  const view = new DataView(buffer);
  if (view.getUint32(0, true) !== MAGIC) throw new FrameError("frame does not start with PCGF");
  const headerLength = view.getUint32(4, true);
  const dataStart = 8 + headerLength;
  if (dataStart > buffer.byteLength) throw new FrameError("frame header overruns the frame");
  const header = JSON.parse(new TextDecoder().decode(new Uint8Array(buffer, 8, headerLength)));

  const arrays = {};
  for (const [name, spec] of Object.entries(header.arrays || {})) {
    const Type = TYPES[spec.dtype];
    if (!Type) throw new FrameError(`array ${name}: unknown dtype ${spec.dtype}`);
    const byteOffset = dataStart + spec.offset;
    const byteLength = spec.count * Type.BYTES_PER_ELEMENT;
    if (spec.offset % 4 !== 0 || byteOffset + byteLength > buffer.byteLength) {
      throw new FrameError(`array ${name}: offset ${spec.offset}, count ${spec.count} outside the frame`);
    }
    arrays[name] = LITTLE_ENDIAN && byteOffset % Type.BYTES_PER_ELEMENT === 0
      ? new Type(buffer, byteOffset, spec.count)
      : readSwapped(view, Type, byteOffset, spec.count);
  }
  return { header, arrays };
}

// The slow path for a big-endian machine or a misaligned header: read element by element.
function readSwapped(view, Type, byteOffset, count) {
  const out = new Type(count);
  const size = Type.BYTES_PER_ELEMENT;
  const read = Type === Float32Array ? "getFloat32" : size === 4 ? "getUint32" : "getUint16";
  for (let i = 0; i < count; i++) out[i] = view[read](byteOffset + i * size, true);
  return out;
}
