// A shim of the MakeCode micro:bit APIs that relay/main.ts and robot/main.ts use, so their
// logic runs under Node. One Ether holds the virtual clock (1 ms steps) and the radio; each
// Device is one micro:bit running one firmware file in its own vm context.
//
// Modelled on the device code (pxt-microbit's libs, codal-core's Serial, microbit-dal's
// MicroBitSerial, the radio library), where it matters to the firmware:
// - serial receive: a ring that holds setRxBufferSize(n) bytes (n + 1 slots, one kept
//   empty; 20 by default); bytes arrive at the baud rate; for a delimiter byte the
//   "data received" event fires *before* the byte is stored, and a byte that finds the
//   ring full is dropped (the event still fired);
// - readUntil when the ring holds no delimiter would sleep and then clear the delimiters
//   (no event ever again): the shim throws instead, as firmware must not do that;
// - serial send: bytes leave at the baud rate (a full transmit buffer would make the
//   writer sleep: counted, not modelled);
// - radio: group and frequency band must match; sendBuffer sends at most 19 bytes (the
//   radio library truncates); a receiver keeps 4 packets and drops the rest; a loss hook
//   drops packets on the air; a device does not hear itself;
// - fibers: event handlers and loops (basic.forever: body then 20 ms; loops.everyInterval)
//   run to completion at 1 ms steps; basic.pause inside them is not modelled (throws), so
//   the firmware keeps its timing in loops, never in pauses.
'use strict';
const fs = require('node:fs');
const path = require('node:path');
const vm = require('node:vm');
const ts = require('typescript');

const RADIO_QUEUE = 4; // MICROBIT_RADIO_MAXIMUM_RX_BUFFERS
const RADIO_MAX = 19; // radio.sendBuffer: MAX_PAYLOAD_LENGTH - 1
const RADIO_DEFAULT_BAND = 7; // MICROBIT_RADIO_DEFAULT_FREQUENCY
const FOREVER_YIELD_MS = 20; // basic.forever pauses 20 ms between passes
const SERIAL_DEFAULT_BUFFER = 20; // CODAL_SERIAL_DEFAULT_BUFFER_SIZE
const BAUD = 115200;
const TINYBIT_ADDR = 0x01;
const P12 = 112;

// MakeCode's Buffer: slice takes (offset, length), toString decodes UTF-8.
class MBuffer extends Uint8Array {
  setNumber(fmt, offset, value) {
    const dv = new DataView(this.buffer, this.byteOffset, this.length);
    if (fmt === 'Int16LE') dv.setInt16(offset, value, true);
    else if (fmt === 'UInt16LE') dv.setUint16(offset, value, true);
    else if (fmt === 'UInt8LE') dv.setUint8(offset, value);
    else if (fmt === 'Int32LE') dv.setInt32(offset, value, true);
    else throw new Error('shim: NumberFormat ' + fmt);
  }
  getNumber(fmt, offset) {
    const dv = new DataView(this.buffer, this.byteOffset, this.length);
    if (fmt === 'Int16LE') return dv.getInt16(offset, true);
    if (fmt === 'UInt16LE') return dv.getUint16(offset, true);
    if (fmt === 'UInt8LE') return dv.getUint8(offset);
    if (fmt === 'Int32LE') return dv.getInt32(offset, true);
    throw new Error('shim: NumberFormat ' + fmt);
  }
  slice(offset = 0, length = this.length - offset) {
    return MBuffer.from(this.subarray(offset, offset + length));
  }
  toString() {
    return Buffer.from(this).toString('utf8');
  }
}

const compiled = new Map();
function compile(file) {
  if (!compiled.has(file)) {
    const src = fs.readFileSync(file, 'utf8');
    const out = ts.transpileModule(src, {
      compilerOptions: { target: ts.ScriptTarget.ES2019, module: ts.ModuleKind.None },
      reportDiagnostics: true,
      fileName: path.basename(file),
    });
    if (out.diagnostics && out.diagnostics.length) {
      throw new Error(file + ': ' + out.diagnostics.map((d) => ts.flattenDiagnosticMessageText(d.messageText, '\n')).join('; '));
    }
    compiled.set(file, out.outputText);
  }
  return compiled.get(file);
}

// A small seeded generator (mulberry32), so runs repeat exactly.
function rng(seed) {
  let a = seed >>> 0;
  return () => {
    a = (a + 0x6d2b79f5) >>> 0;
    let t = a;
    t = Math.imul(t ^ (t >>> 15), t | 1);
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

class Ether {
  constructor(seed = 1) {
    this.now = 0;
    this.devices = [];
    this.random = rng(seed);
    // (from, to, bytes) => true drops that packet for that receiver.
    this.loss = () => false;
  }
  load(file, constants = {}) {
    const d = new Device(this, file, constants);
    this.devices.push(d);
    return d;
  }
  // Lose each packet for each receiver with probability p.
  randomLoss(p) {
    this.loss = () => this.random() < p;
  }
  broadcast(from, bytes) {
    for (const d of this.devices) {
      if (d === from || d.group !== from.group || d.band !== from.band || !d.radioOn || d.unplugged) continue;
      if (this.loss(from, d, bytes)) {
        d.radioLost++;
        continue;
      }
      if (d.radioQueue.length >= RADIO_QUEUE) d.radioDropped++;
      else d.radioQueue.push(MBuffer.from(bytes));
    }
  }
  run(ms) {
    const end = this.now + ms;
    while (this.now < end) {
      this.now += 1;
      for (const d of this.devices) if (!d.unplugged) d.isr();
      for (const d of this.devices) if (!d.unplugged) d.schedule();
    }
  }
}

class Device {
  constructor(ether, file, constants) {
    this.ether = ether;
    // Its serial number: distinct per device, the high bit set on some (signed on
    // the device).
    this.serial = (0x9e3779b1 * (ether.devices.length + 1)) >>> 0;
    this.group = 0;
    this.band = RADIO_DEFAULT_BAND;
    this.radioOn = false;
    this.radioQueue = [];
    this.radioDropped = 0;
    this.radioLost = 0;
    this.sent = []; // radio packets: {t, band, bytes}
    // Serial.
    this.rxCapacity = SERIAL_DEFAULT_BUFFER;
    this.rx = [];
    this.rxDropped = 0;
    this.wireIn = []; // bytes from the host not yet arrived
    this.wireOut = []; // bytes to the host not yet arrived
    this.txCapacity = SERIAL_DEFAULT_BUFFER;
    this.txWaits = 0;
    this.hostRx = '';
    this.delimiters = '';
    this.creditIn = 0;
    this.creditOut = 0;
    // Scheduler.
    this.events = [];
    this.loops = [];
    this.onSerial = null;
    this.onRadio = null;
    this.onButton = {};
    // Hardware the firmware drives.
    this.i2c = []; // {t, addr, bytes}
    this.motors = [0, 0, 0, 0]; // Tiny:bit register 0x02: left fwd, left back, right fwd, right back
    this.headlight = null; // register 0x01: [r, g, b]
    this.leds = null; // WS2812 on P12: [[r, g, b], [r, g, b]]
    this.display = null;
    this.calls = [];
    this.unplugged = false; // set by a test: the device stops running and hearing
    let code = compile(file);
    for (const [k, v] of Object.entries(constants)) {
      const re = new RegExp('const ' + k + ' = [^\\n;]+');
      if (!re.test(code)) throw new Error('shim: no constant ' + k + ' in ' + file);
      code = code.replace(re, 'const ' + k + ' = ' + JSON.stringify(v));
    }
    // Top-level state as properties of the context, so tests can read it (device.context.X).
    code = code.replace(/^(const|let) /gm, 'var ');
    this.context = vm.createContext(this.globals());
    vm.runInContext(code, this.context, { filename: file });
  }

  globals() {
    const dev = this;
    const now = () => dev.ether.now;
    const loop = (fn, period) => dev.loops.push({ fn, period, next: now() + 1 });
    return {
      NumberFormat: { Int16LE: 'Int16LE', UInt16LE: 'UInt16LE', UInt8LE: 'UInt8LE', Int32LE: 'Int32LE' },
      Delimiters: { NewLine: '\n' },
      BaudRate: { BaudRate115200: 115200 },
      DigitalPin: { P12 },
      Button: { A: 'A', B: 'B' },
      randint: (a, b) => a + Math.floor(dev.ether.random() * (b - a + 1)),
      basic: {
        forever: (fn) => loop(fn, FOREVER_YIELD_MS),
        pause: () => {
          throw new Error('shim: basic.pause is not modelled; keep timing in loops');
        },
        showString: (s) => {
          dev.display = String(s);
        },
        showNumber: (n) => {
          dev.display = String(n);
        },
        clearScreen: () => {
          dev.display = '';
        },
      },
      loops: { everyInterval: (ms, fn) => loop(fn, Math.max(1, ms)) },
      input: {
        runningTime: now,
        onButtonPressed: (b, fn) => {
          dev.onButton[b] = fn;
        },
      },
      // A signed 32-bit number, as the device's is.
      control: { millis: now, deviceSerialNumber: () => dev.serial | 0 },
      serial: {
        redirectToUSB: () => dev.calls.push(['redirectToUSB']),
        setBaudRate: (b) => dev.calls.push(['setBaudRate', b]),
        setRxBufferSize: (n) => {
          dev.rxCapacity = n & 255;
          dev.rx = [];
        },
        setTxBufferSize: (n) => {
          dev.txCapacity = n & 255;
        },
        delimiters: (d) => d,
        onDataReceived: (delims, fn) => {
          dev.delimiters = delims;
          dev.onSerial = fn;
        },
        readBuffer: (n) => {
          if (n > 0) throw new Error('shim: readBuffer(n > 0) sleeps; not modelled');
          return MBuffer.from(dev.rx.splice(0, dev.rx.length));
        },
        readString: () => Buffer.from(dev.rx.splice(0, dev.rx.length)).toString('latin1'),
        readUntil: (delims) => {
          const i = dev.rx.findIndex((c) => delims.includes(String.fromCharCode(c)));
          if (i < 0) {
            throw new Error('shim: readUntil with no delimiter buffered sleeps and then clears the delimiters (the relay would go deaf)');
          }
          const line = dev.rx.splice(0, i + 1).slice(0, i);
          return Buffer.from(line).toString('latin1');
        },
        writeString: (s) => {
          const bytes = Buffer.from(String(s), 'utf8');
          if (dev.wireOut.length + bytes.length > dev.txCapacity) dev.txWaits++;
          for (const b of bytes) dev.wireOut.push(b);
        },
      },
      radio: {
        setGroup: (g) => {
          dev.group = g;
          dev.radioOn = true;
        },
        setFrequencyBand: (b) => {
          if (b < 0 || b > 83) throw new Error('shim: radio band ' + b);
          dev.band = b;
          dev.radioOn = true;
        },
        setTransmitPower: (p) => dev.calls.push(['setTransmitPower', p]),
        sendBuffer: (buf) => {
          dev.radioOn = true;
          const bytes = Array.from(buf).slice(0, RADIO_MAX);
          dev.sent.push({ t: now(), band: dev.band, bytes });
          dev.ether.broadcast(dev, bytes);
        },
        onReceivedBuffer: (fn) => {
          dev.radioOn = true;
          dev.onRadio = fn;
        },
      },
      pins: {
        createBuffer: (n) => new MBuffer(n),
        i2cWriteBuffer: (addr, buf) => {
          const bytes = Array.from(buf);
          dev.i2c.push({ t: now(), addr, bytes });
          if (addr === TINYBIT_ADDR && bytes[0] === 0x02 && bytes.length === 5) dev.motors = bytes.slice(1);
          if (addr === TINYBIT_ADDR && bytes[0] === 0x01 && bytes.length === 4) dev.headlight = bytes.slice(1);
        },
      },
      light: {
        sendWS2812Buffer: (buf, pin) => {
          if (pin !== P12) throw new Error('shim: WS2812 on pin ' + pin + ', the Tiny:bit has them on P12');
          if (buf.length % 3 !== 0) throw new Error('shim: WS2812 buffer of ' + buf.length + ' bytes');
          const leds = [];
          for (let i = 0; i < buf.length; i += 3) leds.push([buf[i + 1], buf[i], buf[i + 2]]); // GRB on the wire
          dev.leds = leds;
        },
      },
    };
  }

  // One millisecond of interrupts: serial bytes arrive and leave at the baud rate.
  isr() {
    // 8N1: ten bits a byte, each direction on its own.
    this.creditIn = Math.min(this.creditIn + BAUD / 10 / 1000, BAUD / 10 / 1000);
    this.creditOut = Math.min(this.creditOut + BAUD / 10 / 1000, BAUD / 10 / 1000);
    while (this.creditIn >= 1 && this.wireIn.length) {
      this.creditIn -= 1;
      this.receive(this.wireIn.shift());
    }
    while (this.creditOut >= 1 && this.wireOut.length) {
      this.creditOut -= 1;
      this.hostRx += String.fromCharCode(this.wireOut.shift());
    }
  }
  // codal::Serial::dataReceived: the event first, then the byte if the ring has room.
  receive(c) {
    if (this.delimiters.includes(String.fromCharCode(c)) && this.onSerial) this.events.push(this.onSerial);
    if (this.rx.length < this.rxCapacity) this.rx.push(c);
    else this.rxDropped++;
  }
  // The fibers that are due, each run to completion.
  schedule() {
    while (this.events.length) this.events.shift()();
    while (this.onRadio && this.radioQueue.length) this.onRadio(this.radioQueue.shift());
    for (const l of this.loops) {
      if (l.next <= this.ether.now) {
        l.fn();
        l.next = this.ether.now + l.period;
      }
    }
  }

  // Bytes from the host over USB serial.
  hostWrite(s) {
    for (const b of Buffer.from(s, 'latin1')) this.wireIn.push(b);
  }
  // Host side: take every complete line received so far.
  hostRead() {
    const lines = this.hostRx.split('\n');
    this.hostRx = lines.pop();
    return lines;
  }
  // Call a top-level function of the firmware.
  call(name, ...args) {
    return this.context[name](...args);
  }
  press(button) {
    const fn = this.onButton[button];
    if (!fn) throw new Error('shim: no handler for button ' + button);
    this.events.push(fn);
  }
}

// The host's side of docs/protocol.md, to build and read frames in tests.
function crc16(s) {
  let crc = 0xffff;
  for (const ch of Buffer.from(s, 'latin1')) {
    crc ^= ch << 8;
    for (let b = 0; b < 8; b++) crc = crc & 0x8000 ? ((crc << 1) ^ 0x1021) & 0xffff : (crc << 1) & 0xffff;
  }
  return crc;
}
function frame(seq, body) {
  const b = seq + ',' + body;
  return '$' + b + '*' + crc16(b).toString(16).toUpperCase().padStart(4, '0') + '\n';
}
// A frame line (without '\n') as {seq, type, args}, or null if its CRC or shape is wrong.
function parse(line) {
  const m = /^\$([0-9A-Z,-]+)\*([0-9A-F]{4})$/.exec(line);
  if (!m || crc16(m[1]) !== parseInt(m[2], 16)) return null;
  const f = m[1].split(',');
  // Decimal fields as numbers; others (a hex serial number) as text.
  const field = (a) => (/^-?[0-9]+$/.test(a) ? Number(a) : a);
  return { seq: Number(f[0]), type: f[1], args: f.slice(2).map(field) };
}

module.exports = { Ether, MBuffer, frame, parse, crc16, RADIO_QUEUE, RADIO_MAX, P12 };
