#!/bin/sh
# fetch.sh NAME URL REF: put upstream component NAME into /src/NAME, from the build context's upstream/NAME
# (a local checkout given with `harness build --source PATH`: offline) or else by cloning URL at commit REF.
set -eu
name="$1"; url="$2"; ref="$3"
if [ -d "/src/upstream/$name" ] && [ -n "$(ls -A "/src/upstream/$name")" ]; then
    echo "fetch: $name from the local source directory (ref not checked: $ref expected)"
    cp -a "/src/upstream/$name" "/src/$name"
else
    echo "fetch: cloning $name $url at $ref"
    git clone --quiet "$url" "/src/$name"
    git -C "/src/$name" checkout --quiet "$ref"
fi
