"""Indoor/outdoor scene filtering with a Places365 classifier loaded from a local weights file.

The paper drops outdoor scenes from its YouTube frames. `SceneClassifier(weights)` is a torchvision
ResNet-18 with a 365-way head (the Places365 categories below, in the classifier's output order);
`outdoor_mass(rgb)` is the summed softmax probability of the outdoor categories. Nothing is downloaded:
the weights are e.g. the CSAIL `resnet18_places365.pth.tar` (a `state_dict` with `module.` prefixes)
or a plain state dict.

Data sources (read, not copied as code): the category names and their order are those of
`categories_places365.txt` (CSAIL Places365, also shipped at the root of
https://github.com/MatthewChang/video-dqn); the indoor/outdoor flag of each category is that of
`dataset/io_places.txt` in the same repository (1 = indoor, 2 = outdoor), listed in the same order.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import torch
from torch import nn

from vlv.checkpoints import load_matching_state

NUM_PLACES = 365
# Places365 category names (the leading "/x/" of the source file stripped), index = output unit
_NAMES = """
    airfield airplane_cabin airport_terminal alcove alley amphitheater amusement_arcade amusement_park
    apartment_building/outdoor aquarium aqueduct arcade arch archaelogical_excavation archive
    arena/hockey arena/performance arena/rodeo army_base art_gallery art_school art_studio artists_loft
    assembly_line athletic_field/outdoor atrium/public attic auditorium auto_factory auto_showroom
    badlands bakery/shop balcony/exterior balcony/interior ball_pit ballroom bamboo_forest bank_vault
    banquet_hall bar barn barndoor baseball_field basement basketball_court/indoor bathroom
    bazaar/indoor bazaar/outdoor beach beach_house beauty_salon bedchamber bedroom beer_garden
    beer_hall berth biology_laboratory boardwalk boat_deck boathouse bookstore booth/indoor
    botanical_garden bow_window/indoor bowling_alley boxing_ring bridge building_facade bullring
    burial_chamber bus_interior bus_station/indoor butchers_shop butte cabin/outdoor cafeteria campsite
    campus canal/natural canal/urban candy_store canyon car_interior carrousel castle catacomb cemetery
    chalet chemistry_lab childs_room church/indoor church/outdoor classroom clean_room cliff closet
    clothing_store coast cockpit coffee_shop computer_room conference_center conference_room
    construction_site corn_field corral corridor cottage courthouse courtyard creek crevasse crosswalk
    dam delicatessen department_store desert/sand desert/vegetation desert_road diner/outdoor
    dining_hall dining_room discotheque doorway/outdoor dorm_room downtown dressing_room driveway
    drugstore elevator/door elevator_lobby elevator_shaft embassy engine_room entrance_hall
    escalator/indoor excavation fabric_store farm fastfood_restaurant field/cultivated field/wild
    field_road fire_escape fire_station fishpond flea_market/indoor florist_shop/indoor food_court
    football_field forest/broadleaf forest_path forest_road formal_garden fountain galley garage/indoor
    garage/outdoor gas_station gazebo/exterior general_store/indoor general_store/outdoor gift_shop
    glacier golf_course greenhouse/indoor greenhouse/outdoor grotto gymnasium/indoor hangar/indoor
    hangar/outdoor harbor hardware_store hayfield heliport highway home_office home_theater hospital
    hospital_room hot_spring hotel/outdoor hotel_room house hunting_lodge/outdoor ice_cream_parlor
    ice_floe ice_shelf ice_skating_rink/indoor ice_skating_rink/outdoor iceberg igloo industrial_area
    inn/outdoor islet jacuzzi/indoor jail_cell japanese_garden jewelry_shop junkyard kasbah
    kennel/outdoor kindergarden_classroom kitchen lagoon lake/natural landfill landing_deck laundromat
    lawn lecture_room legislative_chamber library/indoor library/outdoor lighthouse living_room
    loading_dock lobby lock_chamber locker_room mansion manufactured_home market/indoor market/outdoor
    marsh martial_arts_gym mausoleum medina mezzanine moat/water mosque/outdoor motel mountain
    mountain_path mountain_snowy movie_theater/indoor museum/indoor museum/outdoor music_studio
    natural_history_museum nursery nursing_home oast_house ocean office office_building office_cubicles
    oilrig operating_room orchard orchestra_pit pagoda palace pantry park parking_garage/indoor
    parking_garage/outdoor parking_lot pasture patio pavilion pet_shop pharmacy phone_booth
    physics_laboratory picnic_area pier pizzeria playground playroom plaza pond porch promenade
    pub/indoor racecourse raceway raft railroad_track rainforest reception recreation_room repair_shop
    residential_neighborhood restaurant restaurant_kitchen restaurant_patio rice_paddy river rock_arch
    roof_garden rope_bridge ruin runway sandbox sauna schoolhouse science_museum server_room shed
    shoe_shop shopfront shopping_mall/indoor shower ski_resort ski_slope sky skyscraper slum snowfield
    soccer_field stable stadium/baseball stadium/football stadium/soccer stage/indoor stage/outdoor
    staircase storage_room street subway_station/platform supermarket sushi_bar swamp swimming_hole
    swimming_pool/indoor swimming_pool/outdoor synagogue/outdoor television_room television_studio
    temple/asia throne_room ticket_booth topiary_garden tower toyshop train_interior
    train_station/platform tree_farm tree_house trench tundra underwater/ocean_deep utility_room valley
    vegetable_garden veterinarians_office viaduct village vineyard volcano volleyball_court/outdoor
    waiting_room water_park water_tower waterfall watering_hole wave wet_bar wheat_field wind_farm
    windmill yard youth_hostel zen_garden
"""
CATEGORIES: tuple[str, ...] = tuple(_NAMES.split())
# io_places.txt's flag per category, same order: 1 indoor, 2 outdoor
_IO_FLAGS = (
    "2111221221212111112111112111112122112111222111122211121112221121112221121221222212122122111211211211"
    "1112221222222211222211121212111121112121222222111222222112221212212211221222112122122122122222211212"
    "2211222212111221212122122122122222211211112212121212212122222112122121222212222211121122222222212112"
    "12112222222122212112111211221121122111222221221222221222221222212"
)
OUTDOOR: tuple[int, ...] = tuple(i for i, f in enumerate("".join(_IO_FLAGS)) if f == "2")
assert len(CATEGORIES) == len("".join(_IO_FLAGS)) == NUM_PLACES
IMAGENET_MEAN = np.array([0.485, 0.456, 0.406], np.float32)
IMAGENET_STD = np.array([0.229, 0.224, 0.225], np.float32)


def places_input(rgb: np.ndarray) -> torch.Tensor:
    """Places365's evaluation transform on an RGB uint8 frame: shorter side to 256, centre 224 x 224
    crop, ImageNet normalisation -> float32 (1, 3, 224, 224)."""
    h, w = rgb.shape[:2]
    scale = 256 / min(h, w)
    nh, nw = max(224, round(h * scale)), max(224, round(w * scale))
    interp = cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR
    img = cv2.resize(np.ascontiguousarray(rgb), (nw, nh), interpolation=interp)
    y0, x0 = (nh - 224) // 2, (nw - 224) // 2
    x = (img[y0 : y0 + 224, x0 : x0 + 224].astype(np.float32) / 255.0 - IMAGENET_MEAN) / IMAGENET_STD
    return torch.from_numpy(np.ascontiguousarray(x.transpose(2, 0, 1)))[None]


def load_places_resnet18(weights_path: str | Path) -> nn.Module:
    """torchvision ResNet-18 with a 365-way head and the state dict at `weights_path` (CSAIL's
    checkpoint layout, `{"state_dict": {"module.<key>": ...}}`, or a plain state dict)."""
    from torchvision.models import resnet18

    path = Path(weights_path)
    model = resnet18(weights=None, num_classes=NUM_PLACES)
    load_matching_state(model, path, "Places365 ResNet-18 weights", "resnet18 (365 classes)",
                        wrapper="state_dict", prefix="module.", shape_hint=" (a 365-way Places head?)")
    return model.eval()


class SceneClassifier:
    """`outdoor_mass(rgb) -> float`: the softmax mass of the outdoor Places365 categories of a frame."""

    def __init__(self, weights_path: str | Path, device: str | torch.device | None = None) -> None:
        self.device = torch.device(device or ("cuda" if torch.cuda.is_available() else "cpu"))
        self.model = load_places_resnet18(weights_path).to(self.device)
        self.outdoor = torch.tensor(OUTDOOR, dtype=torch.long, device=self.device)

    @torch.no_grad()
    def probabilities(self, rgb: np.ndarray) -> torch.Tensor:
        """Softmax over the 365 categories, (365,)."""
        return torch.softmax(self.model(places_input(rgb).to(self.device))[0].float(), 0)

    def outdoor_mass(self, rgb: np.ndarray) -> float:
        return float(self.probabilities(rgb)[self.outdoor].sum())
