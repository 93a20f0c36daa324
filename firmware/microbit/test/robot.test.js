// The car: motors, marker LEDs, headlight, watchdog, id, band, heartbeats.
'use strict';
const { test } = require('node:test');
const assert = require('node:assert/strict');
const { Ether, frame } = require('./shim');
const { lab, chooseId, wheels, replies, frames, ROBOT, RELAY } = require('./lab');

test('at power-up a car is still, dark, and shows "?" until its id is chosen', () => {
  const ether = new Ether();
  const car = ether.load(ROBOT);
  ether.run(5);
  assert.deepEqual(wheels(car), [0, 0]);
  assert.deepEqual(car.headlight, [0, 0, 0]);
  assert.deepEqual(car.leds, [[0, 0, 0], [0, 0, 0]]);
  assert.equal(car.display, '?');
  assert.equal(car.sent.length, 0, 'no heartbeat without an id');
});

test('the buttons choose the id: B next, A previous, wrapping over 0..7', () => {
  const ether = new Ether();
  const car = ether.load(ROBOT);
  ether.run(2);
  const press = (b) => {
    car.press(b);
    ether.run(1);
    return car.display;
  };
  assert.equal(press('B'), '0');
  assert.equal(press('B'), '1');
  assert.equal(press('A'), '0');
  assert.equal(press('A'), '7');
  assert.equal(press('B'), '0');
  const fresh = ether.load(ROBOT);
  ether.run(2);
  fresh.press('A');
  ether.run(1);
  assert.equal(fresh.display, '7');
});

test('one build serves two cars: each takes only the commands for the id it was given', () => {
  const { ether, relay, cars } = lab(2);
  relay.hostWrite(frame(1, 'M,1,90,-90'));
  ether.run(30);
  assert.deepEqual(wheels(cars[1]), [90, -90]);
  assert.deepEqual(wheels(cars[0]), [0, 0]);
  relay.hostWrite(frame(2, 'M,0,40,40'));
  ether.run(30);
  assert.deepEqual(wheels(cars[0]), [40, 40]);
  assert.deepEqual(wheels(cars[1]), [90, -90]);
  // Renumbering a car stops it: the command it followed was robot 1's.
  cars[1].press('B');
  ether.run(1);
  assert.equal(cars[1].display, '2');
  assert.deepEqual(wheels(cars[1]), [0, 0]);
  relay.hostWrite(frame(3, 'M,2,10,20'));
  ether.run(30);
  assert.deepEqual(wheels(cars[1]), [10, 20]);
  assert.deepEqual(replies(relay).map((r) => r.type), ['A', 'A', 'A']);
});

test('marker LEDs: L paints both, C paints front and rear apart, as WS2812 bytes on P12', () => {
  const { ether, relay, cars } = lab(2);
  relay.hostWrite(frame(3, 'L,1,255,0,0'));
  ether.run(20);
  assert.deepEqual(cars[1].leds, [[255, 0, 0], [255, 0, 0]]);
  assert.deepEqual(cars[0].leds, [[0, 0, 0], [0, 0, 0]], 'LED frames are per robot');
  relay.hostWrite(frame(4, 'C,0,255,0,0,0,0,255'));
  ether.run(20);
  assert.deepEqual(cars[0].leds, [[255, 0, 0], [0, 0, 255]], 'front red, rear blue');
  assert.deepEqual(cars[0].headlight, [0, 0, 0], 'the headlight stays dark');
});

test('a car stops by itself when no valid command came for 300 ms', () => {
  const { ether, relay, cars } = lab(1);
  relay.hostWrite(frame(1, 'M,0,200,200'));
  ether.run(30);
  assert.deepEqual(wheels(cars[0]), [200, 200]);
  const motorWrites = () => cars[0].i2c.filter((w) => w.bytes[0] === 0x02);
  // Refreshes every 100 ms keep it going.
  for (let i = 2; i < 6; i++) {
    ether.run(100);
    relay.hostWrite(frame(i, 'M,0,200,200'));
  }
  ether.run(30);
  assert.deepEqual(wheels(cars[0]), [200, 200]);
  const last = motorWrites().at(-1).t;
  ether.run(400);
  assert.deepEqual(wheels(cars[0]), [0, 0]);
  const stoppedAt = motorWrites().at(-1).t;
  assert.ok(stoppedAt - last >= 250 && stoppedAt - last <= 300, `stopped ${stoppedAt - last} ms after`);
});

test('a car ignores packets for other robots and damaged packets', () => {
  const { ether, relay, cars } = lab(2);
  const p = relay.call('stamp', relay.call('motorPacket', 1, 7, 50, 50));
  cars[0].call('handlePacket', p, ether.now);
  assert.deepEqual(wheels(cars[0]), [0, 0]);
  for (let i = 0; i < p.length; i++) {
    for (const x of [1, 0x80, 0xff]) {
      const q = p.slice();
      q[i] ^= x;
      cars[1].call('handlePacket', q, ether.now);
    }
  }
  assert.deepEqual(wheels(cars[1]), [0, 0], 'no damaged packet was taken');
  cars[1].call('handlePacket', p, ether.now);
  assert.deepEqual(wheels(cars[1]), [50, 50]);
});

test('a car hears only its group and band', () => {
  const ether = new Ether();
  const relay = ether.load(require('./lab').RELAY);
  const other = ether.load(ROBOT, { RADIO_GROUP: 43 });
  const car = ether.load(ROBOT);
  ether.run(2);
  chooseId(ether, other, 0);
  chooseId(ether, car, 0);
  relay.hostWrite(frame(1, 'M,0,60,60'));
  ether.run(30);
  assert.deepEqual(wheels(car), [60, 60]);
  assert.deepEqual(wheels(other), [0, 0], 'another lab\'s group');
});

test('only our relay drives a car: packets without its link token are ignored, a stop is not', () => {
  const { ether, relay, cars } = lab(1);
  const car = cars[0];
  // A stranger's relay on the same group and band, and one sending our packet format.
  const stranger = ether.load(RELAY, { TOKEN: (relay.context.TOKEN % 65535) + 1 });
  ether.run(5);
  stranger.hostWrite(frame(1, 'M,0,200,200'));
  ether.run(30);
  assert.deepEqual(wheels(car), [0, 0], "the stranger's command");
  relay.hostWrite(frame(1, 'M,0,60,60'));
  ether.run(30);
  assert.deepEqual(wheels(car), [60, 60], 'our command');
  stranger.hostWrite(frame(2, 'C,0,255,0,0,0,255,0'));
  ether.run(30);
  assert.deepEqual(car.leds, [[0, 0, 0], [0, 0, 0]], "the stranger's colours");
  // Its stop is obeyed: stopping is always safe.
  stranger.hostWrite(frame(3, 'S'));
  ether.run(30);
  assert.deepEqual(wheels(car), [0, 0]);
  // A packet whose token bytes were rewritten to ours but not its checksum: damaged.
  const p = stranger.call('stamp', stranger.call('motorPacket', 0, 9, 90, 90));
  p[2] = relay.context.TOKEN & 255;
  p[3] = relay.context.TOKEN >> 8;
  car.call('handlePacket', p, ether.now);
  assert.deepEqual(wheels(car), [0, 0]);
});

test("a car takes a new relay's token only after its own went silent", () => {
  const { ether, relay, cars } = lab(1);
  const car = cars[0];
  const first = relay.context.TOKEN;
  assert.equal(car.context.token, first, 'bound to the relay it heard first');
  relay.unplugged = true;
  const next = ether.load(RELAY, { TOKEN: (first % 65535) + 1 });
  ether.run(1500);
  assert.equal(car.context.token, first, 'not while the first was heard recently');
  ether.run(2500);
  assert.equal(car.context.token, next.context.TOKEN, 'after FALLBACK_MS of silence');
  next.hostWrite(frame(1, 'M,0,70,70'));
  ether.run(30);
  assert.deepEqual(wheels(car), [70, 70]);
});

test('a stale motor packet is dropped: the radio sequence must move on', () => {
  const { ether, relay, cars } = lab(1);
  const old = relay.call('stamp', relay.call('motorPacket', 0, 5, 40, 40));
  const fresh = relay.call('stamp', relay.call('motorPacket', 0, 6, 80, 80));
  cars[0].call('handlePacket', fresh, ether.now);
  assert.deepEqual(wheels(cars[0]), [80, 80]);
  cars[0].call('handlePacket', old, ether.now);
  assert.deepEqual(wheels(cars[0]), [80, 80], 'the older packet, arriving late, is dropped');
  cars[0].call('handlePacket', fresh, ether.now);
  assert.equal(cars[0].context.lastSeq, 6, 'a repeat changes nothing');
});

test('the id shows until the host lights the markers, then the matrix is dark; idle, it shows again', () => {
  const { ether, relay, cars } = lab(1);
  assert.equal(cars[0].display, '0');
  relay.hostWrite(frame(1, 'C,0,255,0,0,0,255,0'));
  ether.run(30);
  assert.equal(cars[0].display, '', 'dark during the run');
  assert.deepEqual(cars[0].leds, [[255, 0, 0], [0, 255, 0]]);
  for (let i = 0; i < 10; i++) {
    relay.hostWrite(frame(2 + i, 'M,0,50,50'));
    ether.run(400);
    assert.equal(cars[0].display, '', 'still dark while commanded');
  }
  ether.run(5100);
  assert.equal(cars[0].display, '0', 'the id again once idle');
});

test('the heartbeat echoes the marker colours, so the host can confirm them', () => {
  const { ether, relay } = lab(1);
  relay.hostWrite(frame(1, 'C,0,255,20,20,20,255,40'));
  ether.run(500);
  const beats = frames(relay).filter((f) => f.type === 'H');
  const echo = beats.at(-1).args[5];
  const crc8 = (bytes) => {
    let c = 0;
    for (const b of bytes) {
      c ^= b;
      for (let i = 0; i < 8; i++) c = c & 0x80 ? ((c << 1) ^ 0x07) & 0xff : (c << 1) & 0xff;
    }
    return c;
  };
  assert.equal(echo, crc8([255, 20, 20, 20, 255, 40]));
  assert.notEqual(echo, 0);
});
