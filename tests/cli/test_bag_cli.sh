#!/usr/bin/env bash
# Usage: test_bag_cli.sh <sonomap binary> <shared folder>
# sonomap write-bag and `sonomap map <file.bag>`: a dataset mapped from its bag gives the map of
# the dataset itself (the same voxels on the synthetic office; byte for byte, labels included, on
# real 7-Scenes frames with the default network); bad bags and wrong topics are clear errors.
set -uo pipefail
bin=$1
shared=$2
. "$(dirname "$0")/lib.sh"
cd "$tmp" || exit 1
first_lines() { "$bin" info "$1" | grep -E "^(resolution|bounds|voxels)"; }

"$bin" write-bag synthetic:office:6 office.bag --compression lz4 >write.txt 2>write.err
check "write-bag: exit 0" [ $? -eq 0 ]
check "write-bag: reports the file" grep -q "wrote office.bag" write.txt
check "write-bag: a ROS bag 2.0" [ "$(head -c 13 office.bag)" = "#ROSBAG V2.0" ]
"$bin" map synthetic:office:6 -o from_dataset --no-labels --no-renders >/dev/null 2>&1
"$bin" map office.bag -o from_bag --no-labels --no-renders >/dev/null 2>from_bag.err
check "map <bag>: exit 0" [ $? -eq 0 ]
check "map <bag>: says it reads a bag" grep -q "ROS bag office.bag, 6 frames" from_bag.err
first_lines from_dataset/map.smap >dataset.txt
first_lines from_bag/map.smap >bag.txt
check "map <bag>: the same voxels as the dataset" bash -c "[ \$(wc -l <dataset.txt) -eq 3 ] && cmp dataset.txt bag.txt"
"$bin" write-bag synthetic:office:6 part.bag --frames 2:4 --depth-encoding 16UC1 --compression bz2 >/dev/null 2>&1
check "write-bag --frames: two frames" bash -c "'$bin' map part.bag -o part --no-labels --no-renders 2>&1 | grep -q 'ROS bag part.bag, 2 frames'"

# Errors.
echo "not a bag" >text.bag
check "text .bag: named" expect_error "text.bag: not a ROS bag" "$bin" map text.bag -o e1
check "wrong depth topic: the topics it has" \
  expect_error "no depth image messages on /depth (other topics: 6 x /camera/depth/image (sensor_msgs/Image)" \
  "$bin" map office.bag -o e2 --bag-depth-topic /depth
check "wrong world frame" expect_error "no TF path from the sensor frame camera up to the world frame map" \
  "$bin" map office.bag -o e3 --bag-world-frame map
head -c 100000 office.bag >cut.bag
check "truncated bag" expect_error "cut.bag: byte" "$bin" map cut.bag -o e4
check "write-bag over its input" expect_error "same file as the input" "$bin" write-bag office.bag office.bag
check "write-bag: bad compression" expect_error "--compression" "$bin" write-bag synthetic:office:2 x.bag --compression zip
check "write-bag: no frames" expect_error "no frames to write" "$bin" write-bag synthetic:office:2 x.bag --frames 5:
check "write-bag: no file left by a failed write" [ ! -e x.bag ]

# Real frames: the bag of 7-Scenes frames maps to the folder's map, byte for byte.
kitchen="$shared/data/7scenes-redkitchen"
if [ -d "$kitchen" ] && "$bin" models list 2>/dev/null | grep -q "mosaic_r3_s4"; then
  "$bin" write-bag "$kitchen" kitchen.bag --frames 0:12 --compression lz4 >/dev/null 2>&1
  "$bin" map "$kitchen" --frames 0:12 -o kitchen_dir --no-renders >/dev/null 2>&1
  "$bin" map kitchen.bag -o kitchen_bag --no-renders >/dev/null 2>&1
  check "7-Scenes: map from the bag == map from the folder (bytes)" cmp kitchen_dir/map.smap kitchen_bag/map.smap
elif [ "${CI:-}" = "true" ]; then
  fail "../shared/data/7scenes-redkitchen and an installed model present in CI"
else
  echo "skip: real-frame check needs ../shared/data/7scenes-redkitchen and a model (scripts/setup)"
fi

summary "bag"
