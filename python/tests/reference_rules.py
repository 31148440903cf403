"""The rules of SPEC 1-2 for dry roads, written again in plain Python from the spec's text,
independent of the C++ (an oracle for the tests)."""

STANDS = [(0, 0), (0, 4), (4, 0), (4, 3)]  # R, G, Y, B
IN_TAXI = 4
# Walls between columns c|c+1, per row: 1|2 in rows 0 and 1; 0|1 and 2|3 in rows 3 and 4.
WALLS_EAST_OF = {0: {1}, 1: {1}, 2: set(), 3: {0, 2}, 4: {0, 2}}


def encode(row, col, passenger, destination, delivered=0):
    return ((row * 5 + col) * 5 + passenger) * 4 + destination + 500 * delivered


def decode(state):
    delivered, rest = divmod(state, 500)
    destination = rest % 4
    passenger = rest // 4 % 5
    col = rest // 20 % 5
    row = rest // 100
    return row, col, passenger, destination, delivered


def can_move(row, col, action):
    if action == 0:
        return row < 4
    if action == 1:
        return row > 0
    if action == 2:
        return col < 4 and col not in WALLS_EAST_OF[row]
    if action == 3:
        return col > 0 and (col - 1) not in WALLS_EAST_OF[row]
    raise ValueError(action)


def stand_at(row, col):
    return STANDS.index((row, col)) if (row, col) in STANDS else -1


def action_mask(state):
    row, col, passenger, destination, _ = decode(state)
    mask = [int(can_move(row, col, a)) for a in range(4)]
    mask.append(int(passenger < IN_TAXI and stand_at(row, col) == passenger))
    mask.append(int(passenger == IN_TAXI and stand_at(row, col) >= 0))
    return mask


def dry_step(state, action, three_passengers):
    """(next_state, reward, terminated) for a dry step; for a delivery that brings the next
    passenger (three passengers, delivered < 2) next_state is None: the respawn is random,
    and `respawn_ok` checks it."""
    row, col, passenger, destination, delivered = decode(state)
    stand = stand_at(row, col)
    if action < 4:
        if can_move(row, col, action):
            row += (1, -1, 0, 0)[action]
            col += (0, 0, 1, -1)[action]
        return encode(row, col, passenger, destination, delivered), -1.0, False
    if action == 4:
        if passenger < IN_TAXI and stand == passenger:
            return encode(row, col, IN_TAXI, destination, delivered), -1.0, False
        return state, -10.0, False
    if passenger == IN_TAXI and stand == destination:
        if three_passengers and delivered < 2:
            return None, 20.0, False
        return encode(row, col, destination, destination, delivered), 20.0, True
    if passenger == IN_TAXI and stand >= 0:
        return encode(row, col, stand, destination, delivered), -1.0, False
    return state, -10.0, False


def respawn_ok(before, after):
    """After a non-final delivery: the taxi stays, delivered + 1, a new passenger at a stand
    bound for another stand."""
    row, col, _, _, delivered = decode(before)
    r2, c2, passenger, destination, delivered2 = decode(after)
    return ((r2, c2) == (row, col) and delivered2 == delivered + 1 and passenger < 4
            and destination != passenger)


def start_states():
    return [encode(r, c, p, d) for r in range(5) for c in range(5) for p in range(4)
            for d in range(4) if p != d]
