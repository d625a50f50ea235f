<scene version="3.0.0">
    <!-- Lights, textures and spectra against Mitsuba 3 (benchmarks/vs_mitsuba.py): a rotated, scaled
         envmap, a spot light (spectral intensity), a directional light; bitmap textures (bilinear/repeat,
         nearest/mirror with to_uv) on a sphere, a rectangle and a cube, checkerboards on the floor and a
         disk, a sampled-spectrum reflectance. Images from lights-textures/make_assets.py. -->
    <integrator type="path">
        <integer name="max_depth" value="6"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0, -7.5, 3.2" target="0, 0, 0.6" up="0, 0, 1"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="64"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="256"/>
            <integer name="height" value="192"/>
            <rfilter type="gaussian"/>
        </film>
    </sensor>

    <emitter type="envmap">
        <string name="filename" value="lights-textures/env.exr"/>
        <float name="scale" value="0.8"/>
        <transform name="to_world">
            <rotate x="1" angle="90"/>
            <rotate z="1" angle="35"/>
        </transform>
    </emitter>

    <emitter type="spot">
        <spectrum name="intensity" value="400:30, 500:60, 600:90, 700:120"/>
        <float name="cutoff_angle" value="25"/>
        <float name="beam_width" value="12"/>
        <transform name="to_world">
            <lookat origin="2.5, -1.5, 4.5" target="0.3, 0.5, 0"/>
        </transform>
    </emitter>

    <emitter type="directional">
        <vector name="direction" x="-0.4" y="0.6" z="-1"/>
        <rgb name="irradiance" value="0.6, 0.55, 0.5"/>
    </emitter>

    <texture type="bitmap" id="tex">
        <string name="filename" value="lights-textures/tex.png"/>
    </texture>

    <!-- floor: checkerboard -->
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="5"/>
        </transform>
        <bsdf type="diffuse">
            <texture type="checkerboard" name="reflectance">
                <rgb name="color0" value="0.7, 0.7, 0.65"/>
                <rgb name="color1" value="0.15, 0.2, 0.3"/>
                <transform name="to_uv">
                    <scale x="6" y="6"/>
                </transform>
            </texture>
        </bsdf>
    </shape>

    <!-- sphere: bitmap, bilinear, repeat, turned so that the seam and the poles show -->
    <shape type="sphere">
        <float name="radius" value="1"/>
        <transform name="to_world">
            <rotate x="1" angle="60"/>
            <rotate z="1" angle="-30"/>
            <translate x="-1.4" y="0.3" z="1"/>
        </transform>
        <bsdf type="diffuse">
            <ref name="reflectance" id="tex"/>
        </bsdf>
    </shape>

    <!-- standing rectangle: bitmap, nearest, mirror, to_uv -->
    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.9" y="0.9"/>
            <rotate x="1" angle="90"/>
            <rotate z="1" angle="20"/>
            <translate x="1.3" y="1.4" z="1.1"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <texture type="bitmap" name="reflectance">
                    <string name="filename" value="lights-textures/tex.png"/>
                    <string name="filter_type" value="nearest"/>
                    <string name="wrap_mode" value="mirror"/>
                    <transform name="to_uv">
                        <scale x="2.5" y="1.5"/>
                        <translate x="-0.3" y="0.2"/>
                    </transform>
                </texture>
            </bsdf>
        </bsdf>
    </shape>

    <!-- cube: bitmap on every face -->
    <shape type="cube">
        <transform name="to_world">
            <scale value="0.5"/>
            <rotate z="1" angle="30"/>
            <rotate x="1" angle="15"/>
            <translate x="1.1" y="-1.2" z="0.62"/>
        </transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="lights-textures/tex.png"/>
                <string name="wrap_mode" value="clamp"/>
            </texture>
        </bsdf>
    </shape>

    <!-- disk: checkerboard in its (r, phi) uvs, and a small sphere with a sampled-spectrum reflectance -->
    <shape type="disk">
        <transform name="to_world">
            <scale value="0.7"/>
            <translate x="-0.2" y="-1.9" z="0.01"/>
        </transform>
        <bsdf type="diffuse">
            <texture type="checkerboard" name="reflectance">
                <spectrum name="color0" value="400:0.1, 500:0.3, 600:0.8, 700:0.9"/>
                <rgb name="color1" value="0.05, 0.4, 0.2"/>
                <transform name="to_uv">
                    <scale x="4" y="8"/>
                </transform>
            </texture>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="0.2" y="-0.2" z="0.45"/>
        <float name="radius" value="0.45"/>
        <bsdf type="diffuse">
            <spectrum name="reflectance" value="400:0.8, 450:0.7, 500:0.2, 550:0.1, 600:0.3, 700:0.6"/>
        </bsdf>
    </shape>
</scene>
