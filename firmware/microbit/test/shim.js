// A small shim of the MakeCode micro:bit APIs that relay.ts and robot.ts use, so their logic
// runs under Node. One Ether holds the virtual clock (ms) and the radio; each Device is one
// micro:bit running one firmware file in its own vm context.
'use strict';
const fs = require('node:fs');
const path = require('node:path');
const vm = require('node:vm');
const ts = require('typescript');

const RADIO_QUEUE = 4; // the micro:bit radio keeps 4 received packets and drops the rest
const RADIO_MAX = 19; // MakeCode's radio buffer payload limit
const FOREVER_YIELD_MS = 20; // basic.forever pauses 20 ms between passes

class MBuffer extends Uint8Array {
  setNumber(fmt, offset, value) {
    const dv = new DataView(this.buffer, this.byteOffset, this.length);
    if (fmt === 'Int16LE') dv.setInt16(offset, value, true);
    else if (fmt === 'UInt8LE') dv.setUint8(offset, value);
    else throw new Error('shim: NumberFormat ' + fmt);
  }
  getNumber(fmt, offset) {
    const dv = new DataView(this.buffer, this.byteOffset, this.length);
    if (fmt === 'Int16LE') return dv.getInt16(offset, true);
    if (fmt === 'UInt8LE') return dv.getUint8(offset);
    throw new Error('shim: NumberFormat ' + fmt);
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

class Ether {
  constructor() {
    this.now = 0;
    this.devices = [];
  }
  load(file, constants = {}) {
    const d = new Device(this, file, constants);
    this.devices.push(d);
    return d;
  }
  broadcast(from, buf) {
    for (const d of this.devices) {
      if (d === from || d.group !== from.group || !d.onRadio) continue;
      if (d.radioQueue.length >= RADIO_QUEUE) d.radioDropped++;
      else d.radioQueue.push(MBuffer.from(buf));
    }
  }
  // Advance the clock 1 ms at a time: deliver serial lines and radio packets, run loops.
  run(ms) {
    const end = this.now + ms;
    while (this.now < end) {
      this.now += 1;
      for (const d of this.devices) d.tick();
    }
  }
}

class Device {
  constructor(ether, file, constants) {
    this.ether = ether;
    this.group = null;
    this.rx = '';
    this.rxBufferSize = 20;
    this.rxOverflow = 0;
    this.tx = '';
    this.sent = []; // radio packets: {t, bytes}
    this.radioQueue = [];
    this.radioDropped = 0;
    this.onRadio = null;
    this.onSerial = null;
    this.forevers = [];
    this.i2c = []; // {t, addr, bytes}
    this.strips = [];
    this.calls = [];
    let code = compile(file);
    for (const [k, v] of Object.entries(constants)) {
      const re = new RegExp('const ' + k + ' = [^\\n;]+');
      if (!re.test(code)) throw new Error('shim: no constant ' + k + ' in ' + file);
      code = code.replace(re, 'const ' + k + ' = ' + JSON.stringify(v));
    }
    this.context = vm.createContext(this.globals());
    vm.runInContext(code, this.context, { filename: file });
  }

  globals() {
    const dev = this;
    const now = () => dev.ether.now;
    return {
      NumberFormat: { Int16LE: 'Int16LE', UInt8LE: 'UInt8LE' },
      Delimiters: { NewLine: '\n' },
      BaudRate: { BaudRate115200: 115200 },
      DigitalPin: { P12: 'P12' },
      NeoPixelMode: { RGB: 'RGB' },
      basic: {
        forever: (fn) => dev.forevers.push({ fn, next: now() }),
        pause: (ms) => {
          dev.ether.now += ms; // time passes for this fiber; other events run afterwards
        },
        showString: (s) => dev.calls.push(['showString', s]),
        showNumber: (n) => dev.calls.push(['showNumber', n]),
      },
      input: { runningTime: now },
      control: { millis: now },
      serial: {
        redirectToUSB: () => dev.calls.push(['redirectToUSB']),
        setBaudRate: (b) => dev.calls.push(['setBaudRate', b]),
        setRxBufferSize: (n) => {
          dev.rxBufferSize = n;
        },
        delimiters: (d) => d,
        onDataReceived: (delim, fn) => {
          dev.onSerial = fn;
        },
        readUntil: (delim) => {
          const i = dev.rx.indexOf(delim);
          if (i < 0) return '';
          const line = dev.rx.slice(0, i);
          dev.rx = dev.rx.slice(i + 1);
          return line;
        },
        writeString: (s) => {
          dev.tx += s;
        },
        writeLine: (s) => {
          dev.tx += s + '\r\n';
        },
      },
      radio: {
        setGroup: (g) => {
          dev.group = g;
        },
        setTransmitPower: (p) => dev.calls.push(['setTransmitPower', p]),
        sendBuffer: (buf) => {
          if (dev.group === null) throw new Error('radio used before setGroup');
          if (buf.length > RADIO_MAX) throw new Error('radio packet too long: ' + buf.length);
          dev.sent.push({ t: now(), bytes: Array.from(buf) });
          dev.ether.broadcast(dev, buf);
        },
        onReceivedBuffer: (fn) => {
          dev.onRadio = fn;
        },
      },
      pins: {
        createBuffer: (n) => new MBuffer(n),
        i2cWriteBuffer: (addr, buf) => dev.i2c.push({ t: now(), addr, bytes: Array.from(buf) }),
      },
      neopixel: {
        create: (pin, n, mode) => {
          const strip = {
            pin,
            n,
            mode,
            color: null,
            showColor(c) {
              this.color = c;
            },
            show() {},
            clear() {
              this.color = 0;
            },
          };
          dev.strips.push(strip);
          return strip;
        },
        rgb: (r, g, b) => ((r & 255) << 16) | ((g & 255) << 8) | (b & 255),
      },
    };
  }

  // Bytes from the host over USB serial (the micro:bit's RX buffer is bounded).
  hostWrite(s) {
    for (const ch of s) {
      if (this.rx.length >= this.rxBufferSize && !this.rx.includes('\n')) {
        this.rxOverflow++;
        continue;
      }
      this.rx += ch;
    }
  }
  // Host side: take every complete line written so far.
  hostRead() {
    const lines = this.tx.split('\n');
    this.tx = lines.pop();
    return lines;
  }
  tick() {
    while (this.onSerial && this.rx.includes('\n')) this.onSerial();
    while (this.onRadio && this.radioQueue.length) this.onRadio(this.radioQueue.shift());
    for (const f of this.forevers) {
      if (f.next <= this.ether.now) {
        f.fn();
        f.next = this.ether.now + FOREVER_YIELD_MS;
      }
    }
  }
  call(name, ...args) {
    return this.context[name](...args);
  }
}

// The host's side of docs/protocol.md, to build frames in tests.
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

module.exports = { Ether, MBuffer, frame, crc16, RADIO_QUEUE };
