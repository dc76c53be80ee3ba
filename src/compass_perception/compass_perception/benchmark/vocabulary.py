"""The one place for the benchmark vocabulary: 16 affordances, object categories, confusing pairs.

Every other module (mesh library, query generator, name-leak filter, metrics breakdowns, CompassNet
training) reads these names from here. A category lists its names (the canonical name first, then
synonyms: the name-leak filter forbids all of them in query text), its labelled parts with the
affordances each part carries, the scene scale it belongs to ("table" for tabletop objects, "room" for
furniture and vehicles) and, for each *primary* affordance, intent purposes: short base-form verb
phrases that fit that object and not its pair partner. Purposes come in a seen partition (train, val,
test_seen) and an unseen partition (test_unseen only): unseen purposes use verbs and content words that
never occur in a seen purpose (a unit test checks this).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

#: The 16 affordances of the paper, in a fixed order (indices are stored on disk).
AFFORDANCES: tuple[str, ...] = (
    "wrapgrasp",
    "contain",
    "display",
    "grasp",
    "press",
    "ride",
    "stab",
    "open",
    "clean",
    "cut",
    "move",
    "pour",
    "sit",
    "support",
    "tighten",
    "wear",
)
AFFORDANCE_INDEX: dict[str, int] = {a: i for i, a in enumerate(AFFORDANCES)}

#: Affordances answered by "where do I hold it" intents: they target the holding part of an object.
HOLD_AFFORDANCES: tuple[str, ...] = ("grasp", "wrapgrasp")


@dataclass(frozen=True)
class Purposes:
    """Intent purposes of one (category, affordance): base-form verb phrases."""

    seen: tuple[str, ...]
    unseen: tuple[str, ...]


@dataclass(frozen=True)
class Category:
    """An object category: names, labelled parts with affordances, scene scale and intent purposes."""

    name: str
    synonyms: tuple[str, ...]
    parts: dict[str, tuple[str, ...]]
    scene: str
    purposes: dict[str, Purposes] = field(default_factory=dict)

    @property
    def names(self) -> tuple[str, ...]:
        """Every name of the category (canonical name with spaces, then synonyms), lower case."""
        return (self.name.replace("_", " "), *self.synonyms)

    @property
    def affordances(self) -> tuple[str, ...]:
        """All affordances any part carries, in AFFORDANCES order."""
        have = {a for affs in self.parts.values() for a in affs}
        return tuple(a for a in AFFORDANCES if a in have)

    @property
    def primary(self) -> tuple[str, ...]:
        """Affordances with intent purposes (those a positive query may ask for directly)."""
        return tuple(self.purposes)

    @property
    def hold_affordance(self) -> str | None:
        """The affordance of the part a hand holds ("grasp" preferred, else "wrapgrasp"), or None."""
        for a in HOLD_AFFORDANCES:
            if a in self.affordances:
                return a
        return None

    def parts_with(self, affordance: str) -> tuple[str, ...]:
        """Names of the parts that carry `affordance`."""
        return tuple(p for p, affs in self.parts.items() if affordance in affs)


def _p(seen: list[str], unseen: list[str]) -> Purposes:
    return Purposes(tuple(seen), tuple(unseen))


_CATEGORIES: list[Category] = [
    # ---------------------------------------------------------------- cutting and piercing
    Category(
        "knife", ("kitchen knife", "chef's knife", "blade", "cleaver", "paring knife"),
        {"blade": ("cut",), "point": ("stab",), "handle": ("grasp",)}, "table",
        {
            "cut": _p(["slice a loaf of bread", "chop an onion", "dice some tomatoes",
                       "cut a steak into strips"],
                      ["carve the roast turkey", "fillet a whole salmon"]),
            "stab": _p(["pierce the plastic film on a ready meal", "poke a hole in a cardboard box",
                        "puncture the seal of a juice carton"],
                       ["prick the casing of a sausage", "lance a blister in the pastry dough"]),
        },
    ),
    Category(
        "scissors", ("shears", "pair of scissors", "snips"),
        {"blades": ("cut",), "rings": ("grasp",)}, "table",
        {"cut": _p(["cut a sheet of paper", "trim a length of ribbon", "snip the tag off a shirt",
                    "cut out a coupon"],
                   ["shear through some gift wrap", "crop a printed photograph"])},
    ),
    Category(
        "saw", ("handsaw", "hand saw", "hacksaw"),
        {"blade": ("cut",), "handle": ("grasp",)}, "table",
        {"cut": _p(["cut a wooden plank in half", "trim a branch off the tree", "cut a length of timber",
                    "shorten a fence post"],
                   ["sever a thick log", "hack through a pine beam"])},
    ),
    Category(
        "fork", ("dinner fork", "table fork"),
        {"tines": ("stab",), "handle": ("grasp",)}, "table",
        {"stab": _p(["spear a piece of lettuce", "pick up a meatball", "stab a chunk of melon",
                     "eat some spaghetti"],
                    ["skewer a cube of cheddar", "impale a cherry tomato"])},
    ),
    Category(
        "dart", ("darts", "throwing dart"),
        {"point": ("stab",), "barrel": ("grasp",), "flights": ()}, "table",
        {"stab": _p(["hit the bullseye", "throw something pointy at a cork target",
                     "play a round of the pub game with a target", "hit the treble twenty"],
                    ["launch a feathered missile at a sisal disc", "aim for the outer annulus"])},
    ),
    # ---------------------------------------------------------------- containers and pouring
    Category(
        "mug", ("coffee mug", "tea mug", "beer stein", "stein"),
        {"body": ("contain", "wrapgrasp"), "handle": ("grasp",)}, "table",
        {"contain": _p(["drink hot coffee", "sip some tea", "have a hot chocolate",
                        "enjoy a morning espresso"],
                       ["savour a steaming latte", "nurse a cocoa by the fireplace"])},
    ),
    Category(
        "cup", ("paper cup", "plastic cup", "tumbler", "beaker", "drinking glass"),
        {"body": ("contain", "wrapgrasp")}, "table",
        {"contain": _p(["hand out drinks at a party", "drink cold lemonade over ice",
                        "serve a smoothie with a straw", "rinse my mouth after brushing my teeth"],
                       ["gulp a chilled beverage", "offer punch to the visitors"])},
    ),
    Category(
        "bowl", ("soup bowl", "salad bowl", "mixing bowl", "serving bowl"),
        {"body": ("contain", "wrapgrasp")}, "table",
        {"contain": _p(["eat cereal with milk", "serve a salad", "mix pancake batter",
                        "hold some soup"],
                       ["whisk eggs for an omelette", "toss a fruit medley"])},
    ),
    Category(
        "spoon", ("teaspoon", "tablespoon", "soup spoon"),
        {"head": ("contain",), "handle": ("grasp",)}, "table",
        {"contain": _p(["taste the soup", "stir sugar into tea", "scoop ice cream",
                        "eat a yogurt"],
                       ["measure a dose of syrup", "sample the broth"])},
    ),
    Category(
        "pot", ("cooking pot", "saucepan", "stockpot", "casserole"),
        {"body": ("contain",), "handles": ("grasp",), "lid": ("open",)}, "table",
        {"contain": _p(["cook pasta", "boil potatoes", "make a big batch of soup", "simmer a stew"],
                       ["braise some short ribs", "poach a dozen dumplings"])},
    ),
    Category(
        "pan", ("frying pan", "skillet", "frypan", "wok"),
        {"body": ("contain",), "handle": ("grasp",)}, "table",
        {"contain": _p(["fry an egg", "sear a steak", "make pancakes", "cook bacon for breakfast"],
                       ["saute mushrooms", "griddle hash browns"])},
    ),
    Category(
        "kettle", ("electric kettle", "tea kettle"),
        {"body": ("contain",), "spout": ("pour",), "handle": ("grasp",), "lid": ("open",)}, "table",
        {
            "contain": _p(["heat water for tea", "boil water for instant noodles", "boil water quickly",
                           "heat some water"],
                          ["reheat a litre of H2O", "prepare scalding liquid for oatmeal"]),
            "pour": _p(["pour boiling water onto instant noodles", "make pour-over coffee",
                        "pour hot water over tea leaves"],
                       ["drizzle scalding liquid through a filter", "decant steaming liquid into a thermos"]),
        },
    ),
    Category(
        "teapot", ("tea pot",),
        {"body": ("contain",), "spout": ("pour",), "handle": ("grasp",), "lid": ("open",)}, "table",
        {"pour": _p(["serve tea to guests", "pour a round of green tea", "refill the tea for my grandmother",
                     "pour tea for everyone"],
                    ["dispense oolong for the visitors", "share jasmine brew with relatives"])},
    ),
    Category(
        "pitcher", ("jug", "carafe", "water jug", "milk jug"),
        {"body": ("contain",), "spout": ("pour",), "handle": ("grasp",)}, "table",
        {"pour": _p(["serve lemonade at a picnic", "pour milk for the kids", "pour iced water at dinner",
                     "serve orange juice at breakfast"],
                    ["distribute chilled sangria", "splash custard onto a crumble"])},
    ),
    Category(
        "bottle", ("water bottle", "wine bottle", "flask", "bottles"),
        {"body": ("wrapgrasp", "contain"), "neck": ("pour",), "cap": ("open",)}, "table",
        {
            "pour": _p(["pour wine for dinner", "pour some olive oil", "pour a glass of water",
                        "serve sparkling water"],
                       ["dispense vinegar onto greens", "trickle syrup onto waffles"]),
            "open": _p(["uncork the wine", "twist off the lid to drink water",
                        "open a drink to take on a hike"],
                       ["unscrew the closure on mineral H2O", "release the stopper on champagne"]),
        },
    ),
    Category(
        "jar", ("mason jar", "jam jar", "glass jar"),
        {"body": ("contain", "wrapgrasp"), "lid": ("open",)}, "table",
        {
            "contain": _p(["store homemade jam", "keep pickles fresh", "preserve peaches",
                           "keep cookies crisp"],
                          ["stash foreign coins", "conserve chutney for later"]),
            "open": _p(["get a pickle out", "get to the peanut butter", "open the jam for breakfast"],
                       ["unseal the honey", "access marmalade"]),
        },
    ),
    Category(
        "vase", ("flower vase", "urn"),
        {"neck": ("contain",), "body": ("wrapgrasp",)}, "table",
        {"contain": _p(["put roses in water", "arrange some tulips", "show off fresh flowers",
                        "keep a bunch of daisies"],
                       ["showcase lilies", "exhibit dried lavender"])},
    ),
    Category(
        "soda_can", ("soda can", "tin can", "drink can", "can of soda", "beer can"),
        {"body": ("wrapgrasp", "contain"), "tab": ("open",)}, "table",
        {"open": _p(["crack open a fizzy drink", "pop the tab on a cola", "open a cold fizzy drink"],
                    ["unlatch a carbonated beverage", "yank the ring-pull on ginger ale"])},
    ),
    # ---------------------------------------------------------------- tools
    Category(
        "hammer", ("mallet", "claw hammer", "sledgehammer"),
        {"head": ("move",), "handle": ("grasp",)}, "table",
        {"move": _p(["drive a nail into the wall", "hang a picture frame", "knock a tent peg into the ground",
                     "pound a stake into the garden"],
                    ["whack a tack into plywood", "bang a spike into a rail sleeper"])},
    ),
    Category(
        "screwdriver", ("phillips", "flathead", "screw driver"),
        {"tip": ("tighten",), "shaft": (), "handle": ("grasp",)}, "table",
        {"tighten": _p(["tighten a loose screw", "fix the hinge of a cabinet",
                        "remove the battery cover of a toy", "put screws into a bracket"],
                       ["secure a wobbly cupboard knob", "fasten a mailbox latch"])},
    ),
    Category(
        "wrench", ("spanner", "adjustable wrench", "monkey wrench"),
        {"jaw": ("tighten",), "handle": ("grasp",)}, "table",
        {"tighten": _p(["tighten a hex bolt", "loosen a rusty nut", "fix a leaky pipe fitting",
                        "tighten the nuts on a wheel"],
                       ["snug up a lug on the trailer", "torque a plumbing union"])},
    ),
    Category(
        "pliers", ("plier", "pincers", "needle-nose"),
        {"jaws": ("tighten",), "handles": ("grasp",)}, "table",
        {"tighten": _p(["grip a bent wire", "pull out a stubborn staple", "crimp a wire connector",
                        "bend a metal wire into a hook"],
                       ["clamp a fishing lure barb", "pinch a jewellery loop closed"])},
    ),
    Category(
        "spatula", ("turner", "fish slice", "flipper"),
        {"blade": ("move",), "handle": ("grasp",)}, "table",
        {"move": _p(["flip a pancake", "turn over a burger patty", "lift a fried egg onto toast",
                     "flip a grilled cheese sandwich"],
                    ["invert an omelette", "transfer biscuits off a griddle"])},
    ),
    Category(
        "trowel", ("garden trowel", "hand trowel"),
        {"blade": ("move",), "handle": ("grasp",)}, "table",
        {"move": _p(["scoop soil into a planter", "dig a small hole for a seedling", "plant tulip bulbs",
                     "scoop compost into a tray"],
                    ["excavate a pocket for herbs", "repot a cactus"])},
    ),
    Category(
        "shovel", ("spade", "snow shovel"),
        {"blade": ("move",), "handle": ("grasp",)}, "room",
        {"move": _p(["dig a hole for a tree", "clear snow from the driveway", "move a pile of gravel",
                     "dig up the vegetable bed"],
                    ["trench along the hedgerow", "heave mulch into a barrow"])},
    ),
    Category(
        "cart", ("shopping cart", "trolley", "wheelbarrow", "hand truck"),
        {"basket": ("contain",), "frame": (), "wheels": (), "handle": ("move", "grasp")}, "room",
        {"move": _p(["haul groceries to the car", "push the shopping through the store",
                     "wheel heavy boxes across the warehouse", "push luggage through the airport"],
                    ["transport crates down the aisle", "ferry supplies along the corridor"])},
    ),
    # ---------------------------------------------------------------- cleaning
    Category(
        "sponge", ("scouring pad", "scrubber"),
        {"scrub": ("clean",), "foam": ("grasp",)}, "table",
        {"clean": _p(["wash the dirty crockery", "wipe down the counter", "wipe up a spill",
                      "wipe grease off the stove"],
                     ["mop a puddle of gravy off the worktop", "swab the basin"])},
    ),
    Category(
        "brush", ("scrub brush", "dish brush", "scrubbing brush"),
        {"bristles": ("clean",), "handle": ("grasp",)}, "table",
        {"clean": _p(["scrub the grout", "scrub potatoes", "clean the barbecue grill",
                      "scrub a burnt baking tray"],
                     ["scour mildew off tiles", "buff grime out of a cast-iron grate"])},
    ),
    Category(
        "toothbrush", ("tooth brush", "electric toothbrush"),
        {"bristles": ("clean",), "handle": ("grasp",)}, "table",
        {"clean": _p(["clean my teeth", "freshen my breath before bed", "clean my teeth after breakfast",
                      "keep my teeth free of plaque"],
                     ["polish molars", "floss-free dental hygiene routine"])},
    ),
    Category(
        "broom", ("sweeper", "besom", "push broom"),
        {"bristles": ("clean",), "handle": ("grasp",)}, "room",
        {"clean": _p(["sweep the kitchen floor", "clear leaves off the porch", "sweep up crumbs",
                      "sweep the garage"],
                     ["tidy dust from the veranda", "gather sawdust in the workshop"])},
    ),
    # ---------------------------------------------------------------- pressing and displays
    Category(
        "keyboard", ("computer keyboard", "keypad"),
        {"keys": ("press",), "frame": ()}, "table",
        {"press": _p(["type a password", "write an essay", "enter a search query", "type a long email"],
                     ["transcribe an interview", "code a program"])},
    ),
    Category(
        "button", ("push button", "push-button", "doorbell", "buzzer"),
        {"cap": ("press",), "base": ()}, "table",
        {"press": _p(["ring the bell at the front entrance", "call the elevator",
                      "stop the machine in an emergency", "start the quiz round"],
                     ["summon a cab to this storey", "halt a conveyor instantly"])},
    ),
    Category(
        "remote_control", ("remote control", "remote", "clicker", "tv remote"),
        {"buttons": ("press",), "body": ("grasp",)}, "table",
        {"press": _p(["change the tv channel", "turn up the volume on the tv", "switch on the television",
                      "pause the film from across the living area"],
                     ["mute a blaring commercial", "skip to episode five"])},
    ),
    Category(
        "computer_mouse", ("computer mouse", "mouse", "trackball"),
        {"buttons": ("press",), "shell": ("move",)}, "table",
        {"press": _p(["click a link", "double-click a file icon", "select text on a web page",
                      "right-click to open a menu"],
                     ["drag a folder into the recycle bin", "highlight a paragraph"])},
    ),
    Category(
        "laptop", ("notebook computer", "notebook", "macbook"),
        {"screen": ("display",), "keys": ("press",), "base": ()}, "table",
        {"display": _p(["check email on the train", "take notes during a lecture", "work from a cafe",
                        "stream a film in bed"],
                       ["videoconference from a hotel suite", "browse news during a layover"])},
    ),
    Category(
        "monitor", ("computer monitor", "display", "screen", "lcd"),
        {"screen": ("display",), "stand": ()}, "table",
        {"display": _p(["edit a spreadsheet at my office setup", "view the security camera feed",
                        "see the output of my desktop computer", "view two documents side by side"],
                       ["inspect renders on a workstation", "oversee trading charts"])},
    ),
    Category(
        "smartphone", ("phone", "cellphone", "cell phone", "mobile phone", "iphone", "telephone"),
        {"screen": ("display",), "body": ("grasp",)}, "table",
        {"display": _p(["read a text message", "check the map while walking", "look at photos from the trip",
                        "see who is calling"],
                       ["glimpse a notification", "scroll social feeds"])},
    ),
    Category(
        "watch", ("wristwatch", "smartwatch", "timepiece"),
        {"face": ("display",), "strap": ("wear",)}, "table",
        {
            "display": _p(["check the time", "see my heart rate during a run", "look at the date"],
                          ["glance at the hour", "gauge pulse while jogging"]),
            "wear": _p(["keep time on my wrist", "put something on my wrist", "track my steps all day"],
                       ["adorn an arm", "buckle an accessory around a forearm"]),
        },
    ),
    # ---------------------------------------------------------------- wearables
    Category(
        "headphones", ("headphone", "earphones", "earphone", "headset", "earbuds"),
        {"cups": ("wear",), "band": ("grasp",)}, "table",
        {"wear": _p(["listen to music without disturbing anyone", "block out noise on a flight",
                     "hear a podcast privately", "listen to an audiobook on the bus"],
                    ["absorb melodies silently", "muffle jet drone"])},
    ),
    Category(
        "hat", ("cap", "beanie", "fedora", "baseball cap", "sun hat"),
        {"crown": ("wear",), "brim": ("grasp",)}, "table",
        {"wear": _p(["keep the sun off my head", "keep my head warm in winter", "cover my hair at the beach",
                     "shade my eyes at the game"],
                    ["shield a bald scalp", "protect one's noggin from drizzle"])},
    ),
    Category(
        "glasses", ("eyeglasses", "spectacles", "sunglasses", "goggles"),
        {"frame": ("wear",), "lenses": ()}, "table",
        {"wear": _p(["read small print", "see the whiteboard clearly", "read a menu in dim light",
                     "see road signs clearly"],
                    ["correct blurry eyesight", "decipher fine lettering"])},
    ),
    # ---------------------------------------------------------------- opening
    Category(
        "faucet", ("tap", "water tap", "spigot", "mixer tap"),
        {"lever": ("open",), "spout": (), "base": ()}, "table",
        {"open": _p(["get running water", "wash my hands", "fill the sink with water",
                     "rinse vegetables under running water"],
                    ["activate the flow for the basin", "trigger a chilled trickle"])},
    ),
    Category(
        "door", ("doorway", "front door", "gate"),
        {"handle": ("open",), "panel": ()}, "room",
        {"open": _p(["leave the room", "let the guests in", "go into the hallway", "step outside"],
                     ["exit into the corridor", "admit a courier"])},
    ),
    Category(
        "drawer", ("chest of drawers", "dresser", "drawer unit", "drawers", "nightstand"),
        {"handles": ("open",), "fronts": (), "cabinet": ()}, "room",
        {"open": _p(["get a pair of socks", "put away the cutlery", "get a clean shirt",
                     "find my spare keys"],
                    ["retrieve folded underwear", "stow stationery"])},
    ),
    # ---------------------------------------------------------------- riding
    Category(
        "skateboard", ("skate board", "longboard"),
        {"deck": ("ride",), "trucks": (), "wheels": ()}, "room",
        {"ride": _p(["do a kickflip", "cruise down to the skate park", "ride down a half pipe",
                     "roll along the boardwalk doing tricks"],
                    ["ollie over a curb", "grind a handrail"])},
    ),
    Category(
        "surfboard", ("surf board", "bodyboard", "paddleboard"),
        {"deck": ("ride",), "fin": ()}, "room",
        {"ride": _p(["catch a wave", "paddle out beyond the breakers", "ride the swell at the beach",
                     "go out in the surf"],
                    ["shred a glassy peak", "carve across a barrel"])},
    ),
    Category(
        "bicycle", ("bike", "cycle", "mountain bike", "bmx"),
        {"saddle": ("ride",), "handlebar": ("grasp",), "frame": (), "wheels": ()}, "room",
        {"ride": _p(["pedal to work", "go for a ride in the park on pedal power", "pedal up a hill",
                     "ride to school without a motor"],
                    ["spin cranks along a towpath", "commute using leg muscles"])},
    ),
    Category(
        "motorcycle", ("motorbike", "scooter", "moped", "motor bike"),
        {"seat": ("ride",), "handlebar": ("grasp",), "body": (), "wheels": ()}, "room",
        {"ride": _p(["cruise on the highway", "tour the coast with an engine under me",
                     "ride fast on the motorway", "race on a track with a roaring engine"],
                    ["throttle through mountain passes", "zoom along an autobahn"])},
    ),
    # ---------------------------------------------------------------- sitting and supporting
    Category(
        "chair", ("armchair", "dining chair", "office chair"),
        {"seat": ("sit",), "backrest": ("support",), "legs": ()}, "room",
        {"sit": _p(["sit down for dinner", "work at my computer comfortably", "sit upright while I eat",
                    "sit with my back supported while I study"],
                   ["settle at the dining setting", "recline slightly amid a meeting"])},
    ),
    Category(
        "stool", ("bar stool", "footstool", "step stool"),
        {"seat": ("sit",), "legs": ()}, "room",
        {"sit": _p(["sit at the kitchen counter", "perch at the bar", "sit at a tall drafting counter",
                    "sit at a high counter for breakfast"],
                   ["lean briefly beside an island worktop", "squat atop a backless pedestal"])},
    ),
    Category(
        "bench", ("park bench", "pew"),
        {"seat": ("sit",), "legs": ()}, "room",
        {"sit": _p(["wait for the bus sitting down", "sit with two friends side by side",
                    "rest in the park", "sit in a row with my teammates"],
                   ["lounge beside pals outdoors", "linger near a playground"])},
    ),
    Category(
        "sofa", ("couch", "settee", "loveseat"),
        {"seat": ("sit",), "backrest": ("support",), "arms": (), "base": ()}, "room",
        {"sit": _p(["lie back and enjoy a film", "nap in the living room", "relax with the family",
                    "sink into something soft after work"],
                   ["snuggle on cinema evenings", "doze off at home"])},
    ),
    Category(
        "table", ("desk", "dining table", "coffee table", "workbench"),
        {"top": ("support",), "legs": ()}, "room",
        {"support": _p(["spread out a jigsaw puzzle", "lay out dinner for four", "put my groceries down",
                        "set out a board game"],
                       ["unfold architectural blueprints", "stage a buffet"])},
    ),
    Category(
        "shelf", ("bookshelf", "bookcase", "shelving", "shelves"),
        {"boards": ("support",), "sides": ()}, "room",
        {"support": _p(["store my books upright", "show trophies against the wall",
                        "put away picture books", "store paperbacks in rows"],
                       ["archive vinyl records", "exhibit ceramics collection"])},
    ),
    Category(
        "plate", ("dinner plate", "dish", "saucer", "platter"),
        {"face": ("support",), "rim": ("grasp",)}, "table",
        {"support": _p(["serve a slice of cake", "hold my sandwich while I eat", "serve dinner portions",
                        "put a cookie down to eat"],
                       ["present canapes", "garnish a dessert course"])},
    ),
]

#: All categories by canonical name.
CATEGORIES: dict[str, Category] = {c.name: c for c in _CATEGORIES}
#: Category name -> index (the order of CATEGORIES; CompassNet's auxiliary category loss uses it).
CATEGORY_INDEX: dict[str, int] = {name: i for i, name in enumerate(CATEGORIES)}


@dataclass(frozen=True)
class ConfusingPair:
    """Two categories that share `affordance`; intents must tell them apart."""

    a: str
    b: str
    affordance: str

    @property
    def name(self) -> str:
        """Stable identifier, e.g. "knife-scissors:cut"."""
        return f"{self.a}-{self.b}:{self.affordance}"


#: The confusing pairs (38), covering all 16 affordances.
CONFUSING_PAIRS: tuple[ConfusingPair, ...] = tuple(
    ConfusingPair(a, b, aff)
    for a, b, aff in [
        ("knife", "scissors", "cut"),
        ("saw", "knife", "cut"),
        ("saw", "scissors", "cut"),
        ("fork", "knife", "stab"),
        ("dart", "fork", "stab"),
        ("mug", "bowl", "contain"),
        ("pot", "kettle", "contain"),
        ("jar", "vase", "contain"),
        ("kettle", "bottle", "pour"),
        ("teapot", "pitcher", "pour"),
        ("pitcher", "kettle", "pour"),
        ("cup", "bottle", "wrapgrasp"),
        ("soda_can", "vase", "wrapgrasp"),
        ("hammer", "screwdriver", "grasp"),
        ("pan", "pot", "grasp"),
        ("monitor", "laptop", "display"),
        ("smartphone", "watch", "display"),
        ("keyboard", "button", "press"),
        ("remote_control", "computer_mouse", "press"),
        ("skateboard", "surfboard", "ride"),
        ("bicycle", "motorcycle", "ride"),
        ("skateboard", "bicycle", "ride"),
        ("faucet", "door", "open"),
        ("drawer", "door", "open"),
        ("jar", "bottle", "open"),
        ("sponge", "brush", "clean"),
        ("broom", "brush", "clean"),
        ("toothbrush", "brush", "clean"),
        ("spatula", "trowel", "move"),
        ("shovel", "cart", "move"),
        ("chair", "stool", "sit"),
        ("bench", "sofa", "sit"),
        ("table", "shelf", "support"),
        ("plate", "table", "support"),
        ("screwdriver", "wrench", "tighten"),
        ("wrench", "pliers", "tighten"),
        ("headphones", "hat", "wear"),
        ("glasses", "watch", "wear"),
    ]
)
PAIRS_BY_NAME: dict[str, ConfusingPair] = {p.name: p for p in CONFUSING_PAIRS}

#: Intents no object of the library affords (negatives only), seen and unseen partitions.
NEGATIVE_PURPOSES = Purposes(
    seen=("play the violin", "feed the cat", "water the lawn", "fly a kite", "send a fax",
          "knit a scarf", "tune the radio to a jazz station", "paint the fence", "swim a few laps",
          "bake a loaf in the oven", "vacuum the carpet", "iron a shirt"),
    unseen=("serenade my sweetheart on a cello", "groom a poodle", "irrigate orchards",
            "photograph wildlife", "harvest wheat", "sculpt marble"),
)


#: Words of no content (shared by the unseen-partition disjointness checks).
STOP_WORDS = frozenset(
    "a an the to of my in on for at with and from into onto off up out down over by i me some all is it its "
    "one's while after before during amid using without under along across beyond through about as so that "
    "this those these".split()
)


def content_words(text: str) -> set[str]:
    """Lower-case words of `text` minus STOP_WORDS."""
    return set(re.findall(r"[a-z0-9'\-]+", text.lower())) - STOP_WORDS


def word_stem(word: str) -> str:
    """A crude stem (plural, -ed, -ing, -er, -ly endings cut), so "slices" and "slicing" meet "slice"."""
    for end in ("ing", "ies", "ed", "es", "er", "ly", "s", "e"):
        if word.endswith(end) and len(word) - len(end) >= 3:
            return word[: -len(end)]
    return word


def pair_members(pair: ConfusingPair) -> tuple[Category, Category]:
    """The two Category objects of a pair."""
    return CATEGORIES[pair.a], CATEGORIES[pair.b]


def validate_vocabulary() -> None:
    """Raise ValueError when the vocabulary breaks one of its own invariants."""
    for cat in CATEGORIES.values():
        for part, affs in cat.parts.items():
            for a in affs:
                if a not in AFFORDANCE_INDEX:
                    raise ValueError(f"category {cat.name!r} part {part!r}: unknown affordance {a!r}")
        for a, purp in cat.purposes.items():
            if a not in cat.affordances:
                raise ValueError(f"category {cat.name!r} has purposes for {a!r} but no part affords it")
            if len(purp.seen) < 3 or len(purp.unseen) < 2:
                raise ValueError(f"category {cat.name!r} affordance {a!r}: needs >= 3 seen, >= 2 unseen")
        if cat.scene not in ("table", "room"):
            raise ValueError(f"category {cat.name!r}: scene must be 'table' or 'room'")
    for pair in CONFUSING_PAIRS:
        for cname in (pair.a, pair.b):
            if cname not in CATEGORIES:
                raise ValueError(f"pair {pair.name}: unknown category {cname!r}")
            cat = CATEGORIES[cname]
            if pair.affordance not in cat.affordances:
                raise ValueError(f"pair {pair.name}: {cname} does not afford {pair.affordance}")
            if pair.affordance in HOLD_AFFORDANCES:
                if cat.hold_affordance != pair.affordance or not cat.primary:
                    raise ValueError(f"pair {pair.name}: {cname} must hold by {pair.affordance} "
                                     "and have purposes")
            elif pair.affordance not in cat.primary:
                raise ValueError(f"pair {pair.name}: {cname} has no purposes for {pair.affordance}")


validate_vocabulary()
